//! `formation run`: plan a scenario in one process and write its outputs.

use std::path::PathBuf;
use std::time::{Duration, Instant as Clock};

use anyhow::{bail, Context, Result};
use formation_core::integrate::Integrator;
use formation_core::method::{Independent, MethodKind, Repicks};
use formation_core::robot::RobotModel;
use formation_core::sim::{Outcome, Simulation};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::json;

use crate::output::{default_out_dir, write_summary, TrajectoryWriter};
use crate::scenario::{Form, Scenario};

/// What `formation run` was asked to do.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Scenario file.
    pub scenario: PathBuf,
    /// Method (else the scenario's).
    pub method: Option<MethodKind>,
    /// Integrator (else the scenario's).
    pub integrator: Option<Integrator>,
    /// Step size (else the scenario's).
    pub dt: Option<f64>,
    /// End time (else the scenario's).
    pub t_final: Option<f64>,
    /// Output folder (else `runs/<scenario>-<method>-<timestamp>/`).
    pub out: Option<PathBuf>,
    /// No progress bar and no summary on stdout.
    pub quiet: bool,
    /// How the method is evaluated.
    pub form: Form,
}

/// What a run produced.
#[derive(Debug)]
pub struct RunResult {
    /// Output folder.
    pub out_dir: PathBuf,
    /// Metrics, steps, and the failure if any.
    pub outcome: Outcome,
    /// The summary written to `summary.json`.
    pub summary: serde_json::Value,
    /// Wall time of the integration.
    pub wall: Duration,
}

/// Loads, runs and writes. A numerical failure is not an `Err`: it is reported in the result
/// (and in `summary.json`) after the trajectory up to the failure has been written.
pub fn execute(opts: &RunOptions) -> Result<RunResult> {
    let mut sc = Scenario::load(&opts.scenario)?;
    if let Some(w) = sc.warning_text() {
        eprintln!("{w}");
    }
    if let Some(i) = opts.integrator {
        sc.sim.integrator = i;
    }
    if let Some(dt) = opts.dt {
        if !(dt.is_finite() && dt > 0.0) {
            bail!("--dt {dt}: the step size must be a positive number of seconds");
        }
        sc.sim.dt = dt;
    }
    if let Some(t) = opts.t_final {
        if !(t.is_finite() && t > 0.0) {
            bail!("--t-final {t}: the end time must be a positive number of seconds");
        }
        sc.sim.t_final = t;
    }
    if sc.sim.dt > sc.sim.t_final {
        bail!(
            "the step size {} s is longer than the run ({} s): lower --dt or raise --t-final",
            sc.sim.dt,
            sc.sim.t_final
        );
    }
    let kind = opts.method.unwrap_or(sc.default_method);
    let method = sc.build_method(kind, opts.form)?;
    let out_dir = opts.out.clone().unwrap_or_else(|| default_out_dir(sc.name(), kind.name()));
    std::fs::create_dir_all(&out_dir)
        .with_context(|| format!("cannot create the output folder {}", out_dir.display()))?;
    let headings = sc.problem.robots.iter().any(|r| matches!(r.model, RobotModel::UnicycleKinematic { .. }));
    let mut traj = TrajectoryWriter::create(&out_dir, &sc.names, headings)?;

    let mut sim = Simulation::new(sc.problem.clone(), method, &sc.init, sc.sim)
        .map_err(|e| anyhow::anyhow!("{}: cannot start: {e}", sc.path.display()))?;
    let planned = sim.planned_steps() as u64;
    let bar = ProgressBar::with_draw_target(Some(planned), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {msg} [{bar:30}] {pos}/{len} steps, t = {prefix} s, eta {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_message(format!("{} · {}", sc.name(), kind.name()));
    let start = Clock::now();
    let mut shown = false;
    let mut write_err: Option<anyhow::Error> = None;
    let outcome = sim.run(|rec| {
        if write_err.is_none() {
            if let Err(e) = traj.write(rec) {
                write_err = Some(e);
            }
        }
        if rec.step % 256 == 0 {
            if !shown && !opts.quiet && start.elapsed() > Duration::from_secs(1) {
                bar.set_draw_target(ProgressDrawTarget::stderr());
                shown = true;
            }
            bar.set_position(rec.step as u64);
            bar.set_prefix(format!("{:.3}", rec.sample.t));
        }
    });
    let wall = start.elapsed();
    bar.finish_and_clear();
    let traj_path = traj.finish()?;
    if let Some(e) = write_err {
        return Err(e);
    }
    let mut summary = summary_json(&sc, kind, json!(opts.form), &outcome, wall, &traj_path);
    if let Some(r) = sim.method().repicks() {
        summary["choice"] = choice_json(r, &sc.names);
    }
    write_summary(&out_dir, &summary)?;
    Ok(RunResult { out_dir, outcome, summary, wall })
}

/// The `summary.json` of a run: what ran, how it ended, its metrics and every resolved parameter.
pub fn summary_json(
    sc: &Scenario,
    kind: MethodKind,
    form: serde_json::Value,
    outcome: &Outcome,
    wall: Duration,
    traj_path: &std::path::Path,
) -> serde_json::Value {
    let stages = sc.sim.integrator.tableau().stages;
    let error = outcome.error.as_ref().map(|e| {
        let robot = e.cause.robot().map(|r| sc.names[r].clone());
        json!({ "step": e.step, "t": e.t, "robot": robot, "cause": e.cause.to_string(), "message": e.to_string() })
    });
    json!({
        "scenario": sc.name(),
        "file": std::fs::canonicalize(&sc.path).unwrap_or_else(|_| sc.path.clone()).display().to_string(),
        "scenario_hash": format!("{:016x}", sc.hash),
        "method": kind.name(),
        "form": form,
        "integrator": sc.sim.integrator.name(),
        "dt": sc.sim.dt,
        "t_final": sc.sim.t_final,
        "status": if outcome.error.is_some() { "failed" } else { "completed" },
        "error": error,
        "steps": outcome.steps,
        "rhs_evaluations": outcome.steps * stages,
        "wall_time_s": wall.as_secs_f64(),
        "wall_time_per_step_us": wall.as_secs_f64() * 1e6 / outcome.steps.max(1) as f64,
        "metrics": outcome.metrics,
        "trajectory": traj_path.display().to_string(),
        "parameters": {
            "scenario": sc.file,
            "resolved": {
                "sim": sc.sim,
                "drive": sc.problem.drive,
                "robots": sc.problem.robots,
                "lagrange": sc.lagrange,
                "penalty": sc.penalty,
                "projection": sc.projection.as_ref().map(|p| json!({
                    "sigma": p.sigma,
                    "rcond_min": p.rcond_min,
                    "repick_below": p.repick_below,
                    "independent": match &p.independent {
                        Independent::Auto => json!("auto"),
                        Independent::Fixed(list) => json!(coordinate_names(list, &sc.names)),
                    },
                })),
            },
        },
    })
}

/// Method III's choices of independent coordinates: the initial one and every re-pick (count,
/// and the first `REPICK_CAPACITY` with time, rcond before and after, and the new choice).
pub fn choice_json(r: &Repicks, names: &[String]) -> serde_json::Value {
    json!({
        "initial": coordinate_names(r.initial(), names),
        "repicks": r.count(),
        "history": r.iter().map(|e| json!({
            "t": e.t,
            "rcond_before": e.rcond_before,
            "rcond_after": e.rcond_after,
            "independent": coordinate_names(e.independent, names),
        })).collect::<Vec<_>>(),
    })
}

fn coordinate_names(list: &[usize], names: &[String]) -> Vec<String> {
    list.iter().map(|&c| format!("{}.{}", names[c / 2], if c % 2 == 0 { "x" } else { "y" })).collect()
}

/// The short human summary printed after a run.
pub fn human_summary(r: &RunResult) -> String {
    let s = &r.summary;
    let m = &r.outcome.metrics;
    let mut out = String::new();
    let line = |out: &mut String, k: &str, v: String| out.push_str(&format!("  {k:<16} {v}\n"));
    out.push_str(&format!(
        "{} · {} ({} form) · {} · dt {} s · {} steps in {:.3} s\n",
        s["scenario"].as_str().unwrap_or("?"),
        s["method"].as_str().unwrap_or("?"),
        s["form"].as_str().unwrap_or("?"),
        s["integrator"].as_str().unwrap_or("?"),
        s["dt"],
        r.outcome.steps,
        r.wall.as_secs_f64()
    ));
    if let Some(e) = &r.outcome.error {
        line(&mut out, "FAILED", e.to_string());
    }
    line(
        &mut out,
        "formation error",
        format!(
            "max {:.3e} (t = {:.3} s), mean {:.3e}, final {:.3e}",
            m.formation_error_max, m.formation_error_max_t, m.formation_error_mean, m.formation_error_final
        ),
    );
    line(&mut out, "residual ‖C‖", format!("max {:.3e}, final {:.3e}", m.residual_max, m.residual_final));
    let reached = match (m.target_reached, m.target_first_reached_t) {
        (true, Some(t)) => format!("reached (within {} since t = {t:.3} s)", m.target_tolerance),
        (false, Some(t)) => {
            format!("NOT at the target at the end (was within {} at t = {t:.3} s)", m.target_tolerance)
        }
        _ => format!("NOT reached (tolerance {})", m.target_tolerance),
    };
    line(
        &mut out,
        "target",
        format!("centroid {:.4} from it at t = {:.3} s: {reached}", m.centroid_distance_final, m.t_final),
    );
    if let Some(c) = m.clearance_min {
        line(&mut out, "clearance", format!("min {c:.4}"));
    }
    if let Some(rc) = m.rcond_min {
        line(&mut out, "conditioning", format!("min rcond {rc:.3e}"));
    }
    line(&mut out, "outputs", format!("{}/ (trajectory.csv, summary.json)", r.out_dir.display()));
    out
}
