//! `summary.json`: what ran, how it ended, its metrics and every resolved parameter. One type,
//! [`Summary`], written by `formation run` and by the coordinator of a multi-process run (or by
//! the launcher when the coordinator cannot), and read back by the CLI and the report.

use std::path::{Path, PathBuf};
use std::time::Duration;

use formation_core::field::Drive;
use formation_core::integrate::Integrator;
use formation_core::method::{Independent, LagrangeParams, MethodKind, PenaltyParams, Repicks};
use formation_core::metrics::Metrics;
use formation_core::robot::Robot;
use formation_core::sim::{Outcome, SimConfig};
use formation_scenario::{Scenario, ScenarioFile};
use serde::{Deserialize, Serialize};

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// Every step was taken.
    Completed,
    /// A numerical failure, or a process of the run died, stalled or broke the protocol.
    Failed,
    /// Stopped by SIGINT/SIGTERM.
    Terminated,
}

impl std::fmt::Display for RunStatus {
    /// The word summary.json uses.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RunStatus::Completed => "completed",
            RunStatus::Failed => "failed",
            RunStatus::Terminated => "terminated",
        })
    }
}

/// How the method was evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RunForm {
    /// One process, the split form composed (`formation run`, the default).
    Split,
    /// One process, the thesis's matrix form (`formation run --form centralized`).
    Centralized,
    /// One process per robot and a coordinator (`formation launch`).
    MultiProcess,
    /// One process, every robot on its own virtual clock (`formation run --clock sampled`).
    Sampled,
    /// One process per robot on its own real clock (`formation launch --clock realtime`).
    Realtime,
}

/// Why a run did not complete.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunFailure {
    /// The step being taken (the first step is 1), when known.
    pub step: Option<usize>,
    /// Its start time, when known.
    pub t: Option<f64>,
    /// The robot it is attributed to (its name), when there is one.
    pub robot: Option<String>,
    /// The cause, in words.
    pub cause: String,
    /// The whole message (cause with step and time).
    pub message: String,
}

/// Method III's choice of independent coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum IndependentSummary {
    /// `"auto"`.
    Keyword(String),
    /// Coordinates by name (`"A.x"`).
    Coordinates(Vec<String>),
}

/// Method III's resolved parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProjectionSummary {
    /// Baumgarte σ.
    pub sigma: f64,
    /// Smallest accepted rcond of J_d.
    pub rcond_min: f64,
    /// Re-pick threshold of `independent = "auto"`.
    pub repick_below: f64,
    /// The independent coordinates.
    pub independent: IndependentSummary,
}

/// Every parameter as resolved from the file and the defaults.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Resolved {
    /// Time span and integrator (after command-line overrides).
    pub sim: SimConfig,
    /// How robots follow the field.
    pub drive: Drive,
    /// The robots.
    pub robots: Vec<Robot>,
    /// Method I.
    pub lagrange: Option<LagrangeParams>,
    /// Method II.
    pub penalty: Option<PenaltyParams>,
    /// Method III.
    pub projection: Option<ProjectionSummary>,
}

/// The scenario as written and as resolved.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Parameters {
    /// The file as parsed.
    pub scenario: Option<ScenarioFile>,
    /// The resolved values.
    pub resolved: Resolved,
}

/// One re-pick of Method III's coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RepickSummary {
    /// Time of the re-pick.
    pub t: f64,
    /// rcond of J_d before.
    pub rcond_before: f64,
    /// rcond of J_d after.
    pub rcond_after: f64,
    /// The new choice.
    pub independent: Vec<String>,
}

/// Method III's choices over the run: the initial one and every re-pick (count, and the first
/// `REPICK_CAPACITY` with time, rcond before and after, and the new choice).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChoiceSummary {
    /// The initial choice.
    pub initial: Vec<String>,
    /// Number of re-picks.
    pub repicks: usize,
    /// The first re-picks.
    pub history: Vec<RepickSummary>,
}

impl ChoiceSummary {
    /// From the method's record, with coordinates named after the robots.
    pub fn new(r: &Repicks, names: &[String]) -> Self {
        Self {
            initial: coordinate_names(r.initial(), names),
            repicks: r.count(),
            history: r
                .iter()
                .map(|e| RepickSummary {
                    t: e.t,
                    rcond_before: e.rcond_before,
                    rcond_after: e.rcond_after,
                    independent: coordinate_names(e.independent, names),
                })
                .collect(),
        }
    }
}

/// The coordinator's share of a multi-process run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CoordinatorReport {
    /// Stages it took part in (Methods I and III).
    pub stages: u64,
    /// Total time it waited for messages, seconds.
    pub wait_s: f64,
    /// Longest single wait, seconds.
    pub wait_max_s: f64,
}

/// One agent accepted in the handshake.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandshakeEntry {
    /// Robot index.
    pub robot: u32,
    /// Robot name.
    pub name: String,
    /// Its process id.
    pub pid: u32,
}

/// What a multi-process run adds to the summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RuntimeSummary {
    /// The run id.
    pub run_id: String,
    /// Processes of the run (agents and the coordinator).
    pub processes: usize,
    /// How waiting processes waited.
    pub wait: String,
    /// Longest wait for one peer before it is declared stuck, seconds.
    pub timeout_s: f64,
    /// The coordinator's counts.
    pub coordinator: CoordinatorReport,
    /// Each agent's report (None for an agent that never reported).
    pub agents: Vec<Option<formation_link::protocol::agent_to_coordinator::AgentReport>>,
    /// The agents accepted.
    pub handshake: Vec<HandshakeEntry>,
}

/// The `summary.json` of a run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// The scenario file (canonical path).
    pub file: String,
    /// FNV-1a hash of the file's bytes, hexadecimal.
    pub scenario_hash: String,
    /// Method.
    pub method: MethodKind,
    /// How it was evaluated.
    pub form: RunForm,
    /// Integrator.
    pub integrator: Integrator,
    /// Step size, seconds.
    pub dt: f64,
    /// End time, seconds.
    pub t_final: f64,
    /// How it ended.
    pub status: RunStatus,
    /// Why it did not complete.
    pub error: Option<RunFailure>,
    /// Steps completed.
    pub steps: usize,
    /// Right-hand-side evaluations (steps × stages).
    pub rhs_evaluations: usize,
    /// Wall time of the integration, seconds.
    pub wall_time_s: f64,
    /// Wall time per step, microseconds.
    pub wall_time_per_step_us: f64,
    /// What the run measured. `target_reached` is true only for a completed run that ends within
    /// the tolerance; `target_first_reached_t` says when it first came within it, in any run.
    pub metrics: Metrics,
    /// The trajectory file.
    pub trajectory: String,
    /// The scenario as written and resolved.
    pub parameters: Parameters,
    /// Method III's choices of coordinates.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub choice: Option<ChoiceSummary>,
    /// The multi-process runtime's counts.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub runtime: Option<RuntimeSummary>,
    /// The sampled and real-time clocks' loops and links.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub comm: Option<super::CommSummary>,
}

impl Summary {
    /// The summary of a run of `sc` under `kind` that produced `outcome` in `wall` and wrote its
    /// trajectory to `trajectory`. A numerical failure in `outcome` makes it `failed`.
    pub fn new(
        sc: &Scenario,
        kind: MethodKind,
        form: RunForm,
        outcome: &Outcome,
        wall: Duration,
        trajectory: &Path,
    ) -> Self {
        let stages = sc.sim.integrator.tableau().stages;
        let error = outcome.error.as_ref().map(|e| RunFailure {
            step: Some(e.step),
            t: Some(e.t),
            robot: e.cause.robot().and_then(|r| sc.names.get(r).cloned()),
            cause: e.cause.to_string(),
            message: e.to_string(),
        });
        let status = if error.is_some() { RunStatus::Failed } else { RunStatus::Completed };
        let mut s = Self {
            scenario: sc.name().to_string(),
            file: std::fs::canonicalize(&sc.path).unwrap_or_else(|_| sc.path.clone()).display().to_string(),
            scenario_hash: format!("{:016x}", sc.hash),
            method: kind,
            form,
            integrator: sc.sim.integrator,
            dt: sc.sim.dt,
            t_final: sc.sim.t_final,
            status,
            error,
            steps: outcome.steps,
            rhs_evaluations: outcome.steps * stages,
            wall_time_s: wall.as_secs_f64(),
            wall_time_per_step_us: wall.as_secs_f64() * 1e6 / outcome.steps.max(1) as f64,
            metrics: outcome.metrics.clone(),
            trajectory: trajectory.display().to_string(),
            parameters: Parameters {
                scenario: sc.file.clone(),
                resolved: Resolved {
                    sim: sc.sim,
                    drive: sc.problem.drive,
                    robots: sc.problem.robots.clone(),
                    lagrange: sc.lagrange,
                    penalty: sc.penalty.clone(),
                    projection: sc.projection.as_ref().map(|p| ProjectionSummary {
                        sigma: p.sigma,
                        rcond_min: p.rcond_min,
                        repick_below: p.repick_below,
                        independent: match &p.independent {
                            Independent::Auto => IndependentSummary::Keyword("auto".into()),
                            Independent::Fixed(list) => {
                                IndependentSummary::Coordinates(coordinate_names(list, &sc.names))
                            }
                        },
                    }),
                },
            },
            choice: None,
            runtime: None,
            comm: None,
        };
        s.settle();
        s
    }

    /// Marks the run failed (a process died, stalled or broke the protocol) with `failure`.
    pub fn fail(&mut self, failure: RunFailure) {
        self.status = RunStatus::Failed;
        self.error = Some(failure);
        self.settle();
    }

    /// Marks the run as stopped by a signal.
    pub fn terminate(&mut self) {
        self.status = RunStatus::Terminated;
        self.settle();
    }

    /// "Reached" holds only for a run that completed within the tolerance.
    fn settle(&mut self) {
        if self.status != RunStatus::Completed {
            self.metrics.target_reached = false;
        }
    }

    /// Reads `dir/summary.json`.
    pub fn read(dir: &Path) -> anyhow::Result<Self> {
        use anyhow::Context;
        let path = dir.join("summary.json");
        let text =
            std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
        serde_json::from_str(&text)
            .with_context(|| format!("{} is not a summary of formation", path.display()))
    }

    /// Writes `dir/summary.json` (pretty JSON): to a temporary file first, then renamed, so that
    /// a reader never sees half a summary.
    pub fn write(&self, dir: &Path) -> anyhow::Result<PathBuf> {
        use anyhow::Context;
        let path = dir.join("summary.json");
        let tmp = dir.join(".summary.json.tmp");
        let text = serde_json::to_string_pretty(self).context("cannot encode the summary")?;
        std::io::Write::write_all(&mut super::dir::create_private(&tmp)?, (text + "\n").as_bytes())
            .with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, &path).with_context(|| format!("cannot write {}", path.display()))?;
        Ok(path)
    }
}

impl Summary {
    /// The short human summary `formation run` prints at the end (and `formation summary`
    /// prints again); `out_dir` is the run folder.
    pub fn human(&self, out_dir: &Path) -> String {
        let m = &self.metrics;
        let mut out = String::new();
        let line = |out: &mut String, k: &str, v: String| out.push_str(&format!("  {k:<16} {v}\n"));
        let form = match self.form {
            RunForm::Split => "split form",
            RunForm::Centralized => "centralized form",
            RunForm::MultiProcess => "multi-process",
            RunForm::Sampled => "sampled clocks",
            RunForm::Realtime => "real-time, multi-process",
        };
        out.push_str(&format!(
            "{} · {} ({form}) · {} · dt {} s · {} steps in {:.3} s\n",
            self.scenario,
            self.method.name(),
            self.integrator.name(),
            self.dt,
            self.steps,
            self.wall_time_s
        ));
        match (&self.status, &self.error) {
            (RunStatus::Completed, _) => {}
            (RunStatus::Terminated, _) => line(&mut out, "TERMINATED", "stopped by a signal".into()),
            (RunStatus::Failed, Some(e)) => line(&mut out, "FAILED", e.message.clone()),
            (RunStatus::Failed, None) => line(&mut out, "FAILED", "(no cause recorded)".into()),
        }
        line(
            &mut out,
            "formation error",
            format!(
                "max {:.3e} (t = {:.3} s), mean {:.3e}, final {:.3e}",
                m.formation_error_max,
                m.formation_error_max_t,
                m.formation_error_mean,
                m.formation_error_final
            ),
        );
        line(&mut out, "residual ‖C‖", format!("max {:.3e}, final {:.3e}", m.residual_max, m.residual_final));
        let tol = m.target_tolerance;
        let reached = match (self.status, m.target_reached, m.target_first_reached_t) {
            (RunStatus::Completed, true, Some(t)) => format!("reached (within {tol} since t = {t:.3} s)"),
            (RunStatus::Completed, false, Some(t)) => {
                format!("NOT at the target at the end (was within {tol} at t = {t:.3} s)")
            }
            (RunStatus::Completed, _, None) => format!("NOT reached (tolerance {tol})"),
            (_, _, Some(t)) => format!("the run did not complete (first within {tol} at t = {t:.3} s)"),
            (_, _, None) => format!("the run did not complete (never within {tol})"),
        };
        line(
            &mut out,
            "target",
            format!("centroid {:.4} from it at t = {:.3} s: {reached}", m.centroid_distance_final, m.t_final),
        );
        if self.target_moves() {
            line(
                &mut out,
                "tracking error",
                format!(
                    "max {:.4} (t = {:.3} s), final {:.4} (centroid to the moving target)",
                    m.tracking_error_max, m.tracking_error_max_t, m.centroid_distance_final
                ),
            );
        }
        if let Some(text) = saturation_text(m) {
            line(&mut out, "wheel limits", text);
        }
        if let Some(c) = m.clearance_min {
            line(&mut out, "clearance", format!("min {c:.4}"));
        }
        if let Some(rc) = m.rcond_min {
            line(&mut out, "conditioning", format!("min rcond {rc:.3e}"));
        }
        if let Some(c) = &self.comm {
            let lost: u64 = c.links.iter().map(|l| l.lost + l.overwritten).sum();
            let received: u64 = c.links.iter().map(|l| l.received).sum();
            let stale: f64 = c.robots.iter().map(|r| r.stale_s).sum();
            let age = c.links.iter().map(|l| l.age_s.p99).fold(0.0, f64::max);
            line(
                &mut out,
                "communication",
                format!(
                    "{} deadline misses in {} instants · {lost} of {received} messages lost · data age p99 ≤ {age:.4} s · {stale:.3} robot-s stale · {} events",
                    c.misses(),
                    c.ticks(),
                    c.events_total
                ),
            );
        }
        line(&mut out, "outputs", format!("{}/ (trajectory.csv, summary.json)", out_dir.display()));
        out
    }
}

impl Summary {
    /// Whether the scenario's target moves (a `velocity` or `waypoints` in `[target]`).
    pub fn target_moves(&self) -> bool {
        self.parameters
            .scenario
            .as_ref()
            .is_some_and(|f| f.target.velocity.is_some() || f.target.waypoints.is_some())
    }
}

/// What wheel limits did in a run, in words (`None` without limits): how often and from when
/// they clipped, the largest velocity shortfall and the formation error from the first clip on.
pub fn saturation_text(m: &Metrics) -> Option<String> {
    let sat = m.saturation.as_ref()?;
    Some(match (sat.first_t, sat.formation_error_max) {
        (Some(t), Some(e)) => format!(
            "clipped at {} of {} samples from t = {t:.3} s; velocity shortfall max {:.3} m/s; formation error \
             from the first clip on max {e:.3e}",
            sat.samples, m.samples, sat.shortfall_max
        ),
        _ => "never clipped: the offset points moved exactly as point masses".to_string(),
    })
}

fn coordinate_names(list: &[usize], names: &[String]) -> Vec<String> {
    list.iter()
        .map(|&c| {
            let robot = names.get(c / 2).map_or("?", String::as_str);
            format!("{robot}.{}", if c % 2 == 0 { "x" } else { "y" })
        })
        .collect()
}
