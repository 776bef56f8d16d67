//! `formation steer`: move the target of a running real-time run.

use std::path::PathBuf;
use std::process::ExitCode;

use super::report;

/// The arguments of `formation steer` (its help is in main.rs's command table).
#[derive(clap::Args, Debug)]
pub struct SteerArgs {
    /// The run folder of the running real-time run (its --out, or runs/<run id>/).
    pub run_dir: PathBuf,
    /// The new target, x,y.
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    pub target: [f64; 2],
}

/// `--target x,y`.
pub fn parse_point(s: &str) -> Result<[f64; 2], String> {
    let bad = || format!("{s:?}: give the target as x,y (two numbers, e.g. 1.5,-2)");
    let (x, y) = s.split_once(',').ok_or_else(bad)?;
    let (x, y): (f64, f64) = (x.trim().parse().map_err(|_| bad())?, y.trim().parse().map_err(|_| bad())?);
    if !(x.is_finite() && y.is_finite()) {
        return Err(bad());
    }
    Ok([x, y])
}

/// `formation steer`.
pub fn steer(a: &SteerArgs) -> ExitCode {
    match formation_runtime::realtime::steer::send(&a.run_dir, a.target, std::time::Duration::from_secs(5)) {
        Ok(run) => {
            println!("run {run}: the target moves to ({}, {})", a.target[0], a.target[1]);
            ExitCode::SUCCESS
        }
        Err(e) => report(e.into()),
    }
}
