//! The files of a run, read and written without the process code: `trajectory.csv` (written
//! by [`TrajectoryWriter`], read back by [`read_trajectory`]), `summary.json` ([`Summary`]),
//! the run folder ([`dir`]: created private, claimed by one run at a time), outputs the user
//! names ([`write_atomically`]), and the check that a trajectory fits ([`space`]). `formation
//! run`, the runtime's coordinator and launcher, the replay page, the figures and the report
//! all read and write runs through this crate.

mod atomic;
pub mod dir;
mod read;
pub mod space;
mod summary;

pub use atomic::{kind_of, output_target, write_atomically};
pub use formation_link::comm::{CommEvent, CommSummary, LinkComm, Percentiles, RobotComm, EVENTS_KEPT};
pub use read::{read_trajectory, Trajectory};
pub use summary::{
    saturation_text, ChoiceSummary, CoordinatorReport, HandshakeEntry, IndependentSummary, Parameters,
    ProjectionSummary, RepickSummary, Resolved, RunFailure, RunForm, RunStatus, RuntimeSummary, Summary,
};

use std::fs::File;
use std::io::Write;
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

/// `runs/<scenario>-<method>-<timestamp>/`, or with `-2`, `-3`, … appended when a run of the
/// same second took that name.
pub fn default_out_dir(scenario: &str, method: &str) -> PathBuf {
    let base = format!("{scenario}-{method}-{}", timestamp());
    let mut dir = PathBuf::from("runs").join(&base);
    let mut k = 2;
    while dir.exists() {
        dir = PathBuf::from("runs").join(format!("{base}-{k}"));
        k += 1;
    }
    dir
}

/// Claims the run folder of run `run` of `sc` (see [`dir::claim`]) and refuses it if its file
/// system cannot hold the run's trajectory: the one preparation `run` and `launch` share. The
/// claim holds while the returned [`dir::RunDir`] lives.
pub fn prepare_run_dir(
    dir: &Path,
    run: &str,
    sc: &formation_scenario::Scenario,
    existing: dir::Existing,
) -> Result<dir::RunDir> {
    let claimed = dir::claim(dir, run, existing)?;
    let steps = sc.sim.grid(&sc.problem.kinks()).planned_steps() as u64;
    space::check_output_space(dir, steps, sc.problem.n())?;
    Ok(claimed)
}

/// Writes `x` in the shortest form that reads back to the same double: Rust's shortest
/// round-trip digits, in positional notation for moderate magnitudes and in scientific notation
/// (`6.28e-16`) for tiny and huge ones, which positional notation would spell with hundreds of
/// digits.
pub fn write_f64(out: &mut impl std::fmt::Write, x: f64) -> std::fmt::Result {
    let a = x.abs();
    if a == 0.0 || !a.is_finite() || (1e-5..1e16).contains(&a) {
        write!(out, "{x}")
    } else {
        write!(out, "{x:e}")
    }
}

/// How many bytes of rows the writer gathers before it writes them (always whole rows).
const WRITE_CHUNK: usize = 1 << 16;

/// Streams the trajectory to CSV: `t`, then `x, y, vx, vy` of every robot (an offset unicycle's
/// offset point and its planned velocity), then the formation error, then `rcond` (reciprocal
/// condition number of the matrix the method factored in the step's last evaluation; empty for
/// methods that factor nothing), then — when the target moves — `target.x, target.y` and
/// `tracking_error` (the robots' centroid's distance to it), then — when some robot has a
/// heading — the heading `<name>.phi` of every robot (NaN for those without one). Values are
/// written by [`write_f64`], so the file holds the computed doubles exactly. The file only ever
/// receives whole rows, so a writer that is killed leaves a file that ends on a row boundary.
pub struct TrajectoryWriter {
    file: File,
    buf: String,
    path: PathBuf,
    headings: bool,
    /// The target, when it moves.
    target: Option<Motion>,
}

/// Robot names are written into the header as they are; validation allows only characters that
/// need no quoting in CSV (see `formation_scenario`).
fn header(names: &[String], headings: bool, target: bool) -> String {
    let mut h = String::from("t");
    for n in names {
        h.push_str(&format!(",{n}.x,{n}.y,{n}.vx,{n}.vy"));
    }
    h.push_str(",formation_error,rcond");
    if target {
        h.push_str(",target.x,target.y,tracking_error");
    }
    if headings {
        for n in names {
            h.push_str(&format!(",{n}.phi"));
        }
    }
    h.push('\n');
    h
}

impl TrajectoryWriter {
    /// Creates `dir/trajectory.csv` for a run of `p` (robots named `names`): heading columns if
    /// a robot has a heading, target and tracking columns if the target moves.
    pub fn for_problem(dir: &Path, names: &[String], p: &Problem) -> Result<Self> {
        let target = (!p.target.is_fixed()).then(|| p.target.clone());
        Self::open(dir, names, p.has_headings(), target)
    }

    /// Creates `dir/trajectory.csv` for a real-time run of `p`: the target columns always, since
    /// `formation steer` may move the target of a running run ([`TrajectoryWriter::set_target`]).
    pub fn steerable(dir: &Path, names: &[String], p: &Problem) -> Result<Self> {
        Self::open(dir, names, p.has_headings(), Some(p.target.clone()))
    }

    /// From the next row on, the target columns follow `target` (a steered target).
    pub fn set_target(&mut self, target: Motion) {
        self.target = Some(target);
    }

    /// Creates `dir/trajectory.csv` with its header, without target columns.
    pub fn create(dir: &Path, names: &[String], headings: bool) -> Result<Self> {
        Self::open(dir, names, headings, None)
    }

    fn open(dir: &Path, names: &[String], headings: bool, target: Option<Motion>) -> Result<Self> {
        let path = dir.join("trajectory.csv");
        let mut file = dir::create_private(&path)?;
        file.write_all(header(names, headings, target.is_some()).as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(Self { file, buf: String::with_capacity(WRITE_CHUNK + 4096), path, headings, target })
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
        let b = &mut self.buf;
        // Writing into a String cannot fail.
        let _ = write_f64(b, t);
        for k in robots {
            for v in [k.position.x, k.position.y, k.velocity.x, k.velocity.y] {
                b.push(',');
                let _ = write_f64(b, v);
            }
        }
        b.push(',');
        let _ = write_f64(b, formation_error);
        b.push(',');
        if let Some(r) = rcond {
            let _ = write_f64(b, r);
        }
        if let Some(target) = &self.target {
            // As the probe measures it: the centroid, and the target where it is at t.
            let mut centroid = Vec2::zeros();
            for k in robots {
                centroid += k.position;
            }
            centroid /= robots.len() as f64;
            let q = target.position(Instant::at(t));
            for v in [q.x, q.y, (centroid - q).norm()] {
                b.push(',');
                let _ = write_f64(b, v);
            }
        }
        if self.headings {
            for k in robots {
                b.push(',');
                let _ = write_f64(b, k.heading.unwrap_or(f64::NAN));
            }
        }
        b.push('\n');
        if self.buf.len() >= WRITE_CHUNK {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes the rows gathered so far (whole rows, one `write`).
    pub fn flush(&mut self) -> Result<()> {
        if !self.buf.is_empty() {
            self.file
                .write_all(self.buf.as_bytes())
                .with_context(|| format!("cannot write {}", self.path.display()))?;
            self.buf.clear();
        }
        Ok(())
    }

    /// Writes what is left and closes the file.
    pub fn finish(mut self) -> Result<PathBuf> {
        self.flush()?;
        self.file.sync_data().with_context(|| format!("cannot write {}", self.path.display()))?;
        Ok(self.path)
    }
}

/// Cuts a trajectory file after its last complete row (a row that is not ended by a newline was
/// being written when its writer died). Returns the number of data rows kept.
pub fn truncate_to_whole_rows(path: &Path) -> Result<usize> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    if keep < bytes.len() {
        let f = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .with_context(|| format!("cannot open {}", path.display()))?;
        f.set_len(keep as u64).with_context(|| format!("cannot truncate {}", path.display()))?;
    }
    let lines = bytes[..keep].iter().filter(|&&b| b == b'\n').count();
    Ok(lines.saturating_sub(1))
}

#[cfg(test)]
mod tests {
    #[test]
    fn timestamp_has_the_documented_shape() {
        let t = super::timestamp();
        assert_eq!(t.len(), 16, "{t}");
        assert!(t.starts_with("20") && t.ends_with('Z') && t.as_bytes()[8] == b'T');
    }

    #[test]
    fn numbers_are_short_and_exact() {
        let f = |x: f64| {
            let mut s = String::new();
            super::write_f64(&mut s, x).unwrap();
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{s}");
            s
        };
        assert_eq!(f(6.28e-16), "6.28e-16");
        assert_eq!(f(1e-300), "1e-300");
        assert_eq!(f(0.5), "0.5");
        assert_eq!(f(-2.0), "-2");
        assert_eq!(f(0.0), "0");
        assert_eq!(f(1e20), "1e20");
        assert_eq!(f(12345.678), "12345.678");
        for x in [f64::MIN_POSITIVE, f64::MAX, 1e-5, 9.999999999999999e-6, 1e16, std::f64::consts::PI * 1e-9]
        {
            assert!(f(x).len() <= 24, "{x}: {}", f(x));
        }
    }

    #[test]
    fn a_cut_file_keeps_its_whole_rows() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("trajectory.csv");
        std::fs::write(&p, "t,x\n0,1\n0.5,4.").unwrap();
        assert_eq!(super::truncate_to_whole_rows(&p).unwrap(), 1);
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "t,x\n0,1\n");
        assert_eq!(super::truncate_to_whole_rows(&p).unwrap(), 1);
    }
}
