//! `formation run`: plan a scenario in one process and write its outputs.

use std::path::PathBuf;
use std::time::{Duration, Instant as Clock};

use anyhow::{bail, Context, Result};
use formation_core::integrate::Integrator;
use formation_core::method::MethodKind;
use formation_core::sim::{Outcome, Simulation};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use formation_runtime::output::{default_out_dir, ChoiceSummary, RunForm, Summary, TrajectoryWriter};
use formation_scenario::{Form, Scenario};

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
    pub summary: Summary,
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
    let mut traj = TrajectoryWriter::for_problem(&out_dir, &sc.names, &sc.problem)?;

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
    let form = match opts.form {
        Form::Split => RunForm::Split,
        Form::Centralized => RunForm::Centralized,
    };
    let mut summary = Summary::new(&sc, kind, form, &outcome, wall, &traj_path);
    summary.choice = sim.method().repicks().map(|r| ChoiceSummary::new(r, &sc.names));
    summary.write(&out_dir)?;
    Ok(RunResult { out_dir, outcome, summary, wall })
}

/// The short human summary printed after a run.
pub fn human_summary(r: &RunResult) -> String {
    r.summary.human(&r.out_dir)
}
