//! `formation run`: plan a scenario in one process and write its outputs.

use std::path::PathBuf;
use std::time::{Duration, Instant as Clock};

use anyhow::{Context, Result};
use formation_core::method::MethodKind;
use formation_core::sim::{Outcome, Simulation};

use formation_runtime::output::{default_out_dir, ChoiceSummary, RunForm, Summary, TrajectoryWriter};
use formation_runtime::progress::Progress;
use formation_scenario::{Form, Overrides, Scenario};

/// What `formation run` was asked to do.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Scenario file.
    pub scenario: PathBuf,
    /// Method (else the scenario's).
    pub method: Option<MethodKind>,
    /// `--dt`, `--t-final`, `--integrator`: replace the file's values before validation.
    pub overrides: Overrides,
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
    let sc = Scenario::load_with(&opts.scenario, &opts.overrides)?;
    if let Some(w) = sc.warning_text() {
        eprintln!("{w}");
    }
    let kind = opts.method.unwrap_or(sc.default_method);
    let method = sc.build_method(kind, opts.form)?;
    let out_dir = opts.out.clone().unwrap_or_else(|| default_out_dir(sc.name(), kind.name()));
    std::fs::create_dir_all(&out_dir)
        .with_context(|| format!("cannot create the output folder {}", out_dir.display()))?;
    formation_runtime::space::check_output_space(&out_dir, sc.sim.grid(&sc.problem.kinks()).planned_steps() as u64, sc.problem.n())?;
    let mut traj = TrajectoryWriter::for_problem(&out_dir, &sc.names, &sc.problem)?;

    let mut sim = Simulation::new(sc.problem.clone(), method, &sc.init, sc.sim)
        .map_err(|e| anyhow::anyhow!("{}: cannot start: {e}", sc.path.display()))?;
    let mut progress = Progress::new(format!("{} · {}", sc.name(), kind.name()), sc.sim.t_final, opts.quiet);
    let start = Clock::now();
    let mut write_err: Option<anyhow::Error> = None;
    let outcome = sim.run(|rec| {
        if write_err.is_none() {
            if let Err(e) = traj.write(rec) {
                write_err = Some(e);
            }
        }
        progress.update(rec.step as u64, rec.sample.t);
    });
    let wall = start.elapsed();
    progress.finish();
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
