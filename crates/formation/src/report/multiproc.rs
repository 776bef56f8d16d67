//! The multi-process runtime beside the single-process planner: each chapter 7 case rerun as
//! `formation launch` (a coordinator and one agent process per robot), its wall time and the
//! largest difference between the two trajectories.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant as Clock};

use anyhow::{Context, Result};
use formation_core::method::MethodKind;

use formation_runfiles::{read_trajectory, Trajectory};

/// Longest a launch may take before it is killed.
pub const LAUNCH_TIMEOUT: Duration = Duration::from_secs(180);

/// One multi-process rerun.
#[derive(Debug, Clone)]
pub struct LaunchRow {
    /// Scenario name.
    pub case: String,
    /// Method.
    pub kind: MethodKind,
    /// Exit status of `formation launch` (0 completed, 3 numerical stop, …), `None` if killed.
    pub status: Option<i32>,
    /// The coordinator's wall time of the integration (`wall_time_s` of its summary.json).
    pub wall_s: Option<f64>,
    /// From spawning `formation launch` to its exit (process start-up and handshake included).
    pub total_s: f64,
    /// The comparison with the single-process trajectory, or why there is none.
    pub diff: Result<Diff, String>,
}

/// How two trajectories differ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diff {
    /// Rows of each.
    pub rows: (usize, usize),
    /// Largest absolute difference over every time, position, velocity, formation error and
    /// rcond of the rows both have.
    pub max_abs: f64,
    /// Every value of every row equal, bit for bit.
    pub identical: bool,
}

/// Compares two trajectories value by value.
pub fn compare(a: &Trajectory, b: &Trajectory) -> Diff {
    let rows = (a.t.len(), b.t.len());
    let mut max_abs = 0.0f64;
    let mut identical = rows.0 == rows.1 && a.names == b.names;
    let mut see = |x: f64, y: f64| {
        if x.to_bits() != y.to_bits() {
            identical = false;
            let d = (x - y).abs();
            // A number against a NaN (or an empty rcond) counts as infinitely different.
            max_abs = if d.is_nan() { f64::INFINITY } else { max_abs.max(d) };
        }
    };
    for i in 0..rows.0.min(rows.1) {
        see(a.t[i], b.t[i]);
        see(a.formation_error[i], b.formation_error[i]);
        see(a.rcond[i].unwrap_or(f64::NAN), b.rcond[i].unwrap_or(f64::NAN));
        for (pa, pb) in a.pos.iter().zip(&b.pos).chain(a.vel.iter().zip(&b.vel)) {
            see(pa[i][0], pb[i][0]);
            see(pa[i][1], pb[i][1]);
        }
    }
    Diff { rows, max_abs, identical }
}

/// Runs `<exe> launch <scenario> --method <kind> --out <out> -q`, killing it after `timeout`.
/// Returns its exit status (`None` if it was killed or died of a signal) and its duration.
pub fn launch(
    exe: &Path,
    scenario: &Path,
    kind: MethodKind,
    out: &Path,
    timeout: Duration,
) -> Result<(Option<i32>, Duration)> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let log = std::fs::File::create(out.join("launch.stderr"))
        .with_context(|| format!("cannot create {}", out.join("launch.stderr").display()))?;
    let start = Clock::now();
    let mut child = Command::new(exe)
        .arg("launch")
        .arg(scenario)
        .args(["--method", kind.name(), "--out"])
        .arg(out)
        .arg("-q")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .with_context(|| format!("cannot start {} launch", exe.display()))?;
    loop {
        if let Some(st) = child.try_wait().context("cannot wait for formation launch")? {
            return Ok((st.code(), start.elapsed()));
        }
        if start.elapsed() > timeout {
            // The launcher's children die with it (PR_SET_PDEATHSIG).
            let _ = child.kill();
            let _ = child.wait();
            return Ok((None, start.elapsed()));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Launches `scenario` under `kind` in `dir` and compares its trajectory with `single`.
pub fn rerun(exe: &Path, scenario: &Path, kind: MethodKind, single: &Trajectory, dir: &Path) -> LaunchRow {
    let case = scenario.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let (status, total) = match launch(exe, scenario, kind, dir, LAUNCH_TIMEOUT) {
        Ok(r) => r,
        Err(e) => {
            return LaunchRow {
                case,
                kind,
                status: None,
                wall_s: None,
                total_s: 0.0,
                diff: Err(format!("{e:#}")),
            }
        }
    };
    let wall_s = formation_runfiles::Summary::read(dir).ok().map(|s| s.wall_time_s);
    let diff = match status {
        None => Err(format!("killed after {} s", LAUNCH_TIMEOUT.as_secs())),
        Some(_) => read_trajectory(&dir.join("trajectory.csv"))
            .map(|multi| compare(single, &multi))
            .map_err(|e| format!("{e:#}")),
    };
    LaunchRow { case, kind, status, wall_s, total_s: total.as_secs_f64(), diff }
}

/// A fresh scratch folder for the launches' outputs and logs (removed by the caller).
pub fn scratch_dir() -> PathBuf {
    std::env::temp_dir().join(format!("formation-report-{}", std::process::id()))
}
