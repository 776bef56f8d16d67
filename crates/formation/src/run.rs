//! `formation run`: plan a scenario in one process and write its outputs.

use std::path::PathBuf;
use std::time::{Duration, Instant as Clock};

use anyhow::Result;
use formation_core::method::MethodKind;
use formation_core::sim::{Outcome, Simulation};

use crate::progress::Progress;
use formation_runfiles::dir::{Existing, RunDir};
use formation_runfiles::RunFailure;
use formation_runfiles::{default_out_dir, ChoiceSummary, RunForm, Summary, TrajectoryWriter};
use formation_runtime::realtime::ClockMode;
use formation_sampled::sampled;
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
    /// Lock-step (every robot at every integration stage) or every robot on its own sampled clock.
    pub clock: ClockMode,
    /// `--seed`: the network model's seed (else `[network].seed`).
    pub seed: Option<u64>,
    /// What to do when `out` holds an earlier run's results (`--replace`).
    pub existing: Existing,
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
    match opts.clock {
        ClockMode::Lockstep => {}
        ClockMode::Sampled => return execute_sampled(opts, &sc, kind),
        ClockMode::Realtime => {
            anyhow::bail!("--clock realtime runs one process per robot: use `formation launch`")
        }
    }
    let method = sc.build_method(kind, opts.form)?;
    let (claim, mut traj) = outputs(opts, &sc, kind)?;
    let out_dir = claim.path().to_path_buf();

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

/// The run folder (prepared: private, room for the trajectory) and its trajectory file, with
/// the columns every clock writes (headings, a moving target's columns).
fn outputs(opts: &RunOptions, sc: &Scenario, kind: MethodKind) -> Result<(RunDir, TrajectoryWriter)> {
    let out_dir = opts.out.clone().unwrap_or_else(|| default_out_dir(sc.name(), kind.name()));
    let name =
        out_dir.file_name().map_or_else(|| "formation-run".into(), |n| n.to_string_lossy().into_owned());
    let claim = formation_runfiles::prepare_run_dir(&out_dir, &name, sc, opts.existing)?;
    let traj = TrajectoryWriter::for_problem(&out_dir, &sc.names, &sc.problem)?;
    Ok((claim, traj))
}

/// `--clock sampled`: every robot on its own virtual clock, the network modelled; the same
/// outputs as a lock-step run plus summary.json's `comm` section. A robot that died makes the
/// run fail naming it (after the others came to rest).
fn execute_sampled(opts: &RunOptions, sc: &Scenario, kind: MethodKind) -> Result<RunResult> {
    if opts.form != Form::Split {
        anyhow::bail!("--clock sampled runs the split form (each robot its own controller): drop --form");
    }
    let comm = sampled::with_seed(&sc.comm, opts.seed);
    let (claim, mut traj) = outputs(opts, sc, kind)?;
    let out_dir = claim.path().to_path_buf();
    let mut progress =
        Progress::new(format!("{} · {} · sampled", sc.name(), kind.name()), sc.sim.t_final, opts.quiet);
    let mut write_err: Option<anyhow::Error> = None;
    let run = sampled::simulate(sc, kind, &comm, !opts.quiet, |rec| {
        if write_err.is_none() {
            if let Err(e) = traj.write(rec) {
                write_err = Some(e);
            }
        }
        progress.update(rec.step as u64, rec.sample.t);
    })?;
    progress.finish();
    let traj_path = traj.finish()?;
    if let Some(e) = write_err {
        return Err(e);
    }
    let mut summary = Summary::new(sc, kind, RunForm::Sampled, &run.outcome, run.wall, &traj_path);
    summary.comm = Some(run.comm);
    if let Some(d) = run.dead {
        let message = d.message(&sc.names);
        summary.error = Some(RunFailure {
            step: None,
            t: Some(d.ended),
            robot: Some(sc.names[d.robot].clone()),
            cause: message.clone(),
            message,
        });
        summary.status = formation_runfiles::RunStatus::Failed;
        summary.metrics.target_reached = false;
    }
    // summary.json is a pure function of the scenario and the seed (same seed, same bytes):
    // the wall time is shown on stdout only.
    let mut file = summary.clone();
    file.wall_time_s = 0.0;
    file.wall_time_per_step_us = 0.0;
    file.write(&out_dir)?;
    Ok(RunResult { out_dir, outcome: run.outcome, summary, wall: run.wall })
}

/// The short human summary printed after a run.
pub fn human_summary(r: &RunResult) -> String {
    r.summary.human(&r.out_dir)
}
