//! Watching a finished run: the replay page of `formation view` ([`view`]) and the MCAP
//! recording of `formation export --mcap` ([`mcap`]), both made from a run folder
//! (`trajectory.csv`, `summary.json`) and its scenario.
//!
//! Everything that changes with time besides the robots — today only the formation's scheduled
//! edge lengths; moving obstacles and targets once scenarios have them — is looked up per
//! instant here ([`world_at`]), so the page and the recording show whatever the scenario says.

pub mod mcap;
mod protobuf;
pub mod view;
mod world;

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use formation_runfiles::{read_trajectory, Summary, Trajectory};
use formation_scenario::Scenario;

pub use world::{world_at, Keyframe, Shape, WorldState};

/// A run folder read back and checked against its scenario.
#[derive(Debug)]
pub struct RunData {
    /// The folder.
    pub dir: PathBuf,
    /// Its `summary.json`.
    pub summary: Summary,
    /// The scenario it ran.
    pub scenario: Scenario,
    /// Its `trajectory.csv`.
    pub trajectory: Trajectory,
}

impl RunData {
    /// Reads `dir` (written by `formation run` or `formation launch`) and the scenario it ran:
    /// `scenario`, or the file named in `summary.json`. Every problem is an error naming the file:
    /// a missing folder or file, a trajectory shorter than the steps the summary records (a
    /// truncated copy), or robots that are not the scenario's.
    pub fn load(dir: &Path, scenario: Option<&Path>) -> Result<RunData> {
        if !dir.is_dir() {
            bail!(
                "{}: no such run folder (give a folder written by `formation run` or `formation launch`)",
                dir.display()
            );
        }
        let summary = Summary::read(dir)?;
        let file = scenario.map_or_else(|| PathBuf::from(&summary.file), Path::to_path_buf);
        let scenario = Scenario::load(&file).map_err(anyhow::Error::from).with_context(|| {
            format!("the scenario of {} (pass --scenario FILE if it moved)", dir.display())
        })?;
        let csv = dir.join("trajectory.csv");
        let trajectory = read_trajectory(&csv)?;
        let rows = trajectory.t.len();
        if rows < summary.steps + 1 {
            bail!(
                "{}: {rows} rows, but {} records {} steps (the initial state and one row per step): the file is truncated",
                csv.display(),
                dir.join("summary.json").display(),
                summary.steps
            );
        }
        if trajectory.names != scenario.names {
            bail!(
                "{}: robots {} in the header, but the scenario {} has {}: this run is not of that scenario",
                csv.display(),
                list(&trajectory.names),
                scenario.path.display(),
                list(&scenario.names)
            );
        }
        Ok(RunData { dir: dir.to_path_buf(), summary, scenario, trajectory })
    }

    /// The failure time, when the run did not complete: the failing step's start, else the last
    /// row's time.
    pub fn failure_time(&self) -> Option<f64> {
        use formation_runfiles::RunStatus;
        if self.summary.status == RunStatus::Completed {
            return None;
        }
        self.summary.error.as_ref().and_then(|e| e.t).or_else(|| self.trajectory.t.last().copied())
    }
}

/// `A, B, C` (the first 6 and a count).
fn list(names: &[String]) -> String {
    let mut s = names.iter().take(6).cloned().collect::<Vec<_>>().join(", ");
    if names.len() > 6 {
        s.push_str(&format!(", … ({} robots)", names.len()));
    }
    if s.is_empty() {
        s.push_str("(none)");
    }
    s
}

pub use formation_runfiles::write_atomically;
