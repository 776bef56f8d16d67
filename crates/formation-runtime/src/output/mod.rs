//! Run outputs: `trajectory.csv` (written here, read back by [`read_trajectory`]), `summary.json`
//! ([`Summary`]), and the output folder's name.

mod read;
mod summary;

pub use read::{read_trajectory, Trajectory};
pub use summary::{
    ChoiceSummary, CoordinatorReport, HandshakeEntry, IndependentSummary, Parameters, ProjectionSummary,
    RepickSummary, Resolved, RunFailure, RunForm, RunStatus, RuntimeSummary, Summary,
};

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use formation_core::method::RobotKinematics;
use formation_core::motion::Motion;
use formation_core::problem::Problem;
use formation_core::sim::Record;
use formation_core::{Instant, Vec2};

/// UTC timestamp `YYYYMMDDTHHMMSSZ` from the system clock.
pub fn timestamp() -> String {
    let secs =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0)
            as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}{m:02}{d:02}T{:02}{:02}{:02}Z", rem / 3600, (rem / 60) % 60, rem % 60)
}

/// `runs/<scenario>-<method>-<timestamp>/`
pub fn default_out_dir(scenario: &str, method: &str) -> PathBuf {
    PathBuf::from("runs").join(format!("{scenario}-{method}-{}", timestamp()))
}

/// Streams the trajectory to CSV: `t`, then `x, y, vx, vy` of every robot (an offset unicycle's
/// offset point and its planned velocity), then the formation error, then `rcond` (reciprocal
/// condition number of the matrix the method factored in the step's last evaluation; empty for
/// methods that factor nothing), then — when the target moves — `target.x, target.y` and
/// `tracking_error` (the robots' centroid's distance to it), then — when some robot is a
/// unicycle — the heading `<name>.phi` of every robot (NaN for those without one). Values are
/// written in Rust's shortest round-trip form, so the file holds the computed doubles exactly.
pub struct TrajectoryWriter {
    out: BufWriter<File>,
    path: PathBuf,
    headings: bool,
    /// The target, when it moves.
    target: Option<Motion>,
}

impl TrajectoryWriter {
    /// Creates `dir/trajectory.csv` for a run of `p` (robots named `names`): heading columns if
    /// a robot has a heading, target and tracking columns if the target moves.
    pub fn for_problem(dir: &Path, names: &[String], p: &Problem) -> Result<Self> {
        let target = (!p.target.is_fixed()).then(|| p.target.clone());
        Self::open(dir, names, p.has_headings(), target)
    }

    /// Creates `dir/trajectory.csv` with its header, without target columns.
    pub fn create(dir: &Path, names: &[String], headings: bool) -> Result<Self> {
        Self::open(dir, names, headings, None)
    }

    fn open(dir: &Path, names: &[String], headings: bool, target: Option<Motion>) -> Result<Self> {
        let path = dir.join("trajectory.csv");
        let f = File::create(&path).with_context(|| format!("cannot create {}", path.display()))?;
        let mut out = BufWriter::with_capacity(1 << 16, f);
        let mut header = String::from("t");
        for n in names {
            header.push_str(&format!(",{n}.x,{n}.y,{n}.vx,{n}.vy"));
        }
        header.push_str(",formation_error,rcond");
        if target.is_some() {
            header.push_str(",target.x,target.y,tracking_error");
        }
        if headings {
            for n in names {
                header.push_str(&format!(",{n}.phi"));
            }
        }
        writeln!(out, "{header}").with_context(|| format!("cannot write {}", path.display()))?;
        Ok(Self { out, path, headings, target })
    }

    /// Appends one row.
    pub fn write(&mut self, r: &Record) -> Result<()> {
        self.write_row(r.sample.t, r.robots, r.sample.formation_error, r.sample.rcond)
    }

    /// Appends one row from its parts.
    pub fn write_row(
        &mut self,
        t: f64,
        robots: &[RobotKinematics],
        formation_error: f64,
        rcond: Option<f64>,
    ) -> Result<()> {
        let o = &mut self.out;
        let res: std::io::Result<()> = (|| {
            write!(o, "{t}")?;
            for k in robots {
                write!(o, ",{},{},{},{}", k.position.x, k.position.y, k.velocity.x, k.velocity.y)?;
            }
            write!(o, ",{formation_error},")?;
            if let Some(r) = rcond {
                write!(o, "{r}")?;
            }
            if let Some(target) = &self.target {
                // As the probe measures it: the centroid, and the target where it is at t.
                let mut centroid = Vec2::zeros();
                for k in robots {
                    centroid += k.position;
                }
                centroid /= robots.len() as f64;
                let q = target.position(Instant::at(t));
                write!(o, ",{},{},{}", q.x, q.y, (centroid - q).norm())?;
            }
            if self.headings {
                for k in robots {
                    write!(o, ",{}", k.heading.unwrap_or(f64::NAN))?;
                }
            }
            writeln!(o)
        })();
        res.with_context(|| format!("cannot write {}", self.path.display()))
    }

    /// Flushes the file.
    pub fn finish(mut self) -> Result<PathBuf> {
        self.out.flush().with_context(|| format!("cannot write {}", self.path.display()))?;
        Ok(self.path)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn timestamp_has_the_documented_shape() {
        let t = super::timestamp();
        assert_eq!(t.len(), 16, "{t}");
        assert!(t.starts_with("20") && t.ends_with('Z') && t.as_bytes()[8] == b'T');
    }
}
