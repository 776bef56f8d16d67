//! `formation launch`: a run with every robot as its own process, and what it prints at the end.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Result};
use formation_link::{RunId, Termination};
use formation_runfiles::Summary;
use formation_runtime::launch::{LaunchOptions, Launched, Placement};
use formation_scenario::Scenario;

use super::transport::{launch_over, RuntimeArgs, TransportArg};
use super::{existing, export_mcap, report, MethodArg, TimeArgs};

/// The arguments of `formation launch` (its help is in main.rs's command table).
#[derive(clap::Args, Debug)]
pub struct LaunchArgs {
    /// Scenario file.
    pub scenario: PathBuf,
    /// Method (default: the scenario's).
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    /// Output and log folder (default runs/<run id>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub time: TimeArgs,
    #[command(flatten)]
    pub rt: RuntimeArgs,
    /// Run id (default: a fresh one from the scenario, method, pid and time).
    #[arg(long)]
    pub run: Option<String>,
    /// No progress lines.
    #[arg(long, short)]
    pub quiet: bool,
    /// Also write the run as an MCAP recording when it ends (see `formation export`).
    #[arg(long, value_name = "FILE")]
    pub mcap: Option<PathBuf>,
    /// Where each process runs (TOML: the coordinator's address and, per role, the command
    /// prefix that reaches its host; see `formation_runtime::launch::Placement`). Needs
    /// --transport zenoh.
    #[arg(long, value_name = "FILE")]
    pub hosts: Option<PathBuf>,
    /// --out may hold an earlier run's results: replace them (without it, such a folder is
    /// refused). A folder another run is writing into is refused either way.
    #[arg(long)]
    pub replace: bool,
}

/// `formation launch`.
pub fn launch(a: LaunchArgs) -> ExitCode {
    let quiet = a.quiet;
    let launched = match start(&a) {
        Ok(l) => l,
        Err(e) => return report(e),
    };
    let summary = Summary::read(&launched.out);
    match &summary {
        Ok(s) => say(&launched, s, quiet),
        Err(e) => eprintln!("error: run {}: no summary ({e:#})", launched.run),
    }
    // The recording is made from the run folder once the run has ended.
    if let (Some(file), Ok(_)) = (&a.mcap, &summary) {
        if let Err(e) = export_mcap(&launched.out, file, quiet) {
            let code = report(e);
            return if launched.status == 0 { code } else { ExitCode::from(launched.status) };
        }
    }
    ExitCode::from(launched.status)
}

/// Checks the options, starts the run and waits for it.
fn start(a: &LaunchArgs) -> Result<Launched> {
    // The processes load the scenario themselves; its warnings are shown here once.
    if let Some(w) =
        Scenario::load_with(&a.scenario, &a.time.overrides()).ok().and_then(|sc| sc.warning_text())
    {
        eprintln!("{w}");
    }
    let run = a.run.as_deref().map(RunId::new).transpose().map_err(|e| anyhow::anyhow!("--run: {e}"))?;
    let termination =
        Termination::install().map_err(|e| anyhow::anyhow!("cannot install the signal handler: {e}"))?;
    let hosts = match &a.hosts {
        None => None,
        Some(_) if a.rt.transport != TransportArg::Zenoh => {
            bail!("--hosts places processes on other hosts, which only --transport zenoh reaches")
        }
        Some(file) => {
            let robots = Scenario::load_with(&a.scenario, &a.time.overrides())?.problem.n();
            Some(formation::hosts::Hosts::load(file, robots)?)
        }
    };
    let opts = LaunchOptions {
        shared: a.rt.shared(a.scenario.clone(), a.method, &a.time),
        out: a.out.clone(),
        run,
        quiet: a.quiet,
        exe: hosts.as_ref().and_then(|h| h.exe.clone()),
        placement: Placement::default(),
        existing: existing(a.replace),
    };
    launch_over(&a.rt, hosts.as_ref(), opts, &termination)
}

/// The lines a launch ends with: the outcome, real-time figures, where the files are; a failure
/// is always said, `--quiet` or not.
fn say(l: &Launched, s: &Summary, quiet: bool) {
    if !quiet {
        let processes = s.runtime.as_ref().map_or(0, |r| r.processes);
        println!(
            "run {} ({processes} processes): {} · {} steps in {:.3} s · formation error max {:.3e} · centroid {:.4} from the target",
            l.run,
            s.status,
            s.steps,
            s.wall_time_s,
            s.metrics.formation_error_max,
            s.metrics.centroid_distance_final,
        );
        if let Some(c) = &s.comm {
            let worst =
                c.robots.iter().chain(c.coordinator.as_ref()).map(|r| r.jitter_s.p99).fold(0.0, f64::max);
            println!(
                "real time: {} of {} control instants missed · loop jitter p99 up to {:.3} ms",
                c.misses(),
                c.ticks(),
                worst * 1e3
            );
        }
    }
    if let Some(e) = &s.error {
        eprintln!("error: run {} stopped: {}", l.run, e.message);
    }
    if !quiet {
        let out = l.out.display();
        println!("results: {out}/trajectory.csv, {out}/summary.json");
        println!("logs:    {out}/coordinator.log, {out}/agent-<k>.log");
    }
}
