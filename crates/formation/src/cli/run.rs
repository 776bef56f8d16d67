//! `formation run`: one scenario planned in one process.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::ValueEnum;
use formation::run::{execute, human_summary, RunOptions};
use formation_runtime::{EXIT_NUMERICAL, EXIT_PEER};

use super::{existing, export_mcap, report, FormArg, MethodArg, TimeArgs};

/// `--clock`.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ClockArg {
    /// Every process at every integration stage.
    Lockstep,
    /// Every robot on its own virtual clock (one process).
    Sampled,
    /// Every robot on its own real clock (one process each).
    Realtime,
}

impl From<ClockArg> for formation_runtime::realtime::ClockMode {
    fn from(c: ClockArg) -> Self {
        match c {
            ClockArg::Lockstep => Self::Lockstep,
            ClockArg::Sampled => Self::Sampled,
            ClockArg::Realtime => Self::Realtime,
        }
    }
}

/// The arguments of `formation run` (its help is in main.rs's command table).
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Scenario file (TOML; see configs/ and docs/scenario-format.md).
    pub scenario: PathBuf,
    /// Constrained-dynamics method (default: the scenario's `[scenario].method`).
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    #[command(flatten)]
    pub time: TimeArgs,
    /// Output folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// No progress, no summary on stdout.
    #[arg(long, short)]
    pub quiet: bool,
    /// Also write the run as an MCAP recording (see `formation export`).
    #[arg(long, value_name = "FILE")]
    pub mcap: Option<PathBuf>,
    /// Evaluate the split form (what the multi-process runtime computes, default) or the
    /// thesis's centralized matrix form; they agree to round-off.
    #[arg(long, value_enum, default_value = "split")]
    pub form: FormArg,
    /// lockstep: every robot at every integration stage (the thesis's model); sampled: every
    /// robot's controller on its own virtual clock (`[control]`), messages through the
    /// network model (`[network]`), deterministic (same seed, same bytes).
    #[arg(long, value_enum, default_value = "lockstep")]
    pub clock: ClockArg,
    /// Seed of the network model (default `[network].seed`, else 1).
    #[arg(long)]
    pub seed: Option<u64>,
    /// --out may hold an earlier run's results: replace them (without it, such a folder is
    /// refused). A folder another run is writing into is refused either way.
    #[arg(long)]
    pub replace: bool,
}

/// `formation run`.
pub fn run(a: RunArgs) -> ExitCode {
    let quiet = a.quiet;
    let opts = RunOptions {
        scenario: a.scenario,
        method: a.method.map(Into::into),
        overrides: a.time.overrides(),
        out: a.out,
        quiet,
        form: a.form.into(),
        clock: a.clock.into(),
        seed: a.seed,
        existing: existing(a.replace),
    };
    let r = match execute(&opts) {
        Ok(r) => r,
        Err(e) => return report(e),
    };
    if !quiet {
        print!("{}", human_summary(&r));
    }
    if let Some(file) = &a.mcap {
        if let Err(e) = export_mcap(&r.out_dir, file, quiet) {
            return report(e);
        }
    }
    if let Some(e) = &r.outcome.error {
        eprintln!("error: the run stopped at {e}");
        return ExitCode::from(EXIT_NUMERICAL);
    }
    if let Some(f) = &r.summary.error {
        eprintln!("error: {}", f.message);
        return ExitCode::from(EXIT_PEER);
    }
    ExitCode::SUCCESS
}
