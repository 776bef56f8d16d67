//! `formation steer RUN --target x,y`: moving the target of a running real-time run.
//!
//! The request is a [`Request::Steer`] status frame sealed by the run's codec (sender
//! [`TOOL_ID`], a fresh instance, the run's tag and MAC), so only a holder of the run's secret
//! can steer. A real-time launch keeps the secret in `<run folder>/<run id>.secret`, mode 0600
//! in a folder of mode 0700, for the run's lifetime (removed when the run ends): the user who
//! started the run can steer it, nobody else can read the key. The frame travels through the
//! run folder's mailbox `requests/` (written to a temporary name, renamed into place), which
//! the coordinator reads every [`MAILBOX_EVERY`]: it works identically over every transport and
//! needs no endpoint of the tool's own; the tool runs where the run folder is (the coordinator's
//! host). The coordinator refuses a frame that does not open, that is not a tool's, or whose
//! instance it has seen before (a replayed file), then broadcasts [`Control::Steer`] to every
//! agent with the time from which the new target holds; every process retargets its copy of
//! the field ([`retarget`]) from that time on, and the trajectory's target columns show it.
//!
//! [`Control::Steer`]: formation_link::protocol::coordinator_to_agent::Control::Steer

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::time::Duration;

use formation_core::field::{FieldError, Term, VelocityAttraction};
use formation_core::motion::Motion;
use formation_core::problem::Problem;
use formation_core::Vec2;

use formation_link::ids::{RunId, TOOL_ID};
use formation_link::protocol::agent_to_coordinator::Status;
use formation_link::protocol::control::Request;
use formation_link::protocol::wire::{Codec, WireError};
use formation_link::secret::{RunSecret, SecretError};

/// How often the coordinator looks into the mailbox.
pub(crate) const MAILBOX_EVERY: Duration = Duration::from_millis(50);

/// The mailbox folder of a run folder.
pub(crate) fn mailbox(run_dir: &Path) -> PathBuf {
    run_dir.join("requests")
}

/// Why a target cannot be moved, or a request cannot be delivered.
#[derive(Debug, thiserror::Error)]
pub enum SteerError {
    /// The field refuses the new target (inside an obstacle, outside the workspace, …).
    #[error("the field refuses the target ({x}, {y}): {source}")]
    Field {
        /// x.
        x: f64,
        /// y.
        y: f64,
        /// Why.
        #[source]
        source: FieldError,
    },
    /// Not a finite point.
    #[error("the target ({x}, {y}) is not a finite point")]
    NonFinite {
        /// x.
        x: f64,
        /// y.
        y: f64,
    },
    /// The folder is not a running real-time run.
    #[error(
        "{dir}: no <run id>.secret here: is it the folder of a running `formation launch --clock realtime`?"
    )]
    NotRunning {
        /// The folder.
        dir: String,
    },
    /// The run's secret could not be read.
    #[error(transparent)]
    Secret(#[from] SecretError),
    /// The secret file's name is no run id.
    #[error("{0}")]
    RunId(#[from] formation_link::ids::RunIdError),
    /// Writing the request failed.
    #[error("cannot write the request into {dir}: {source}")]
    Io {
        /// The mailbox.
        dir: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Encoding failed.
    #[error(transparent)]
    Wire(#[from] WireError),
    /// Nobody took the request.
    #[error("the run in {dir} did not take the request within {waited:?} (has it ended?)")]
    NotTaken {
        /// The folder.
        dir: String,
        /// How long the tool waited.
        waited: Duration,
    },
}

/// Moves the target of every term of `p`'s field (and the metrics' target) to the fixed point
/// `q`. Repulsive terms keep their obstacles; a navigation function is rebuilt about the new
/// target (its conditions checked again).
pub(crate) fn retarget(p: &mut Problem, q: Vec2) -> Result<(), SteerError> {
    if !(q.x.is_finite() && q.y.is_finite()) {
        return Err(SteerError::NonFinite { x: q.x, y: q.y });
    }
    let to = Motion::Fixed(q);
    let err = |source| SteerError::Field { x: q.x, y: q.y, source };
    let mut terms = p.field.terms.clone();
    for t in &mut terms {
        *t = match t.clone() {
            Term::Attraction(a) => Term::Attraction(a.moving(to.clone()).map_err(err)?),
            Term::Composite(a) => Term::Composite(a.moving(to.clone()).map_err(err)?),
            Term::Firas(f) => Term::Firas(f),
            Term::GeCui(g) => {
                let obstacle = g.motion().clone();
                Term::GeCui(g.moving(obstacle, to.clone()).map_err(err)?)
            }
            Term::Navigation(n) => {
                let obstacles = n.obstacle_motions().to_vec();
                Term::Navigation(n.moving(to.clone(), obstacles).map_err(err)?)
            }
            Term::Velocity(v) => {
                let (ap, m, av, n) = v.gains();
                Term::Velocity(VelocityAttraction::new(to.clone(), ap, m, av, n).map_err(err)?)
            }
        };
    }
    p.field.terms = terms;
    p.target = to;
    Ok(())
}

/// The run id and secret of the real-time run in `run_dir` (its `<run id>.secret`).
pub(crate) fn run_secret(run_dir: &Path) -> Result<(RunId, RunSecret), SteerError> {
    let not = || SteerError::NotRunning { dir: run_dir.display().to_string() };
    let entries = std::fs::read_dir(run_dir).map_err(|_| not())?;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(id) = name.strip_suffix(".secret") {
            let run = RunId::new(id)?;
            let secret = RunSecret::from_file(&e.path())?;
            return Ok((run, secret));
        }
    }
    Err(not())
}

/// Writes a steering request into the mailbox of `run_dir` and waits up to `wait` for the
/// coordinator to take it.
pub fn send(run_dir: &Path, target: [f64; 2], wait: Duration) -> Result<RunId, SteerError> {
    let q = Vec2::new(target[0], target[1]);
    if !(q.x.is_finite() && q.y.is_finite()) {
        return Err(SteerError::NonFinite { x: q.x, y: q.y });
    }
    let (run, secret) = run_secret(run_dir)?;
    let mut inst = [0u8; 8];
    formation_link::secret::fill_random(&mut inst).map_err(|e| SteerError::Secret(SecretError::Random(e)))?;
    let instance = u64::from_le_bytes(inst);
    let codec = Codec::new(run.tag(), &secret, TOOL_ID, instance);
    let mut frame = Vec::new();
    codec.status(0, &Status::Request(Request::Steer { target }), &mut frame)?;
    let dir = mailbox(run_dir);
    let io = |source| SteerError::Io { dir: dir.display().to_string(), source };
    let tmp = dir.join(format!(".{instance:016x}.tmp"));
    let file = dir.join(format!("{instance:016x}.frame"));
    {
        use std::io::Write;
        use std::os::unix::fs::OpenOptionsExt;
        let mut f =
            std::fs::OpenOptions::new().write(true).create_new(true).mode(0o600).open(&tmp).map_err(io)?;
        f.write_all(&frame).map_err(io)?;
    }
    std::fs::rename(&tmp, &file).map_err(io)?;
    let start = std::time::Instant::now();
    while file.exists() {
        if start.elapsed() > wait {
            let _ = std::fs::remove_file(&file);
            return Err(SteerError::NotTaken { dir: run_dir.display().to_string(), waited: wait });
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    Ok(run)
}

/// The coordinator's side of the mailbox.
#[derive(Debug)]
pub(crate) struct Mailbox {
    dir: PathBuf,
    seen: HashSet<u64>,
    /// Frames refused (not opening, not a tool's, replayed).
    pub refused: u64,
}

impl Mailbox {
    /// Creates the (private) mailbox folder of `run_dir`.
    pub fn create(run_dir: &Path) -> std::io::Result<Self> {
        use std::os::unix::fs::DirBuilderExt;
        let dir = mailbox(run_dir);
        match std::fs::DirBuilder::new().mode(0o700).create(&dir) {
            Err(e) if e.kind() != std::io::ErrorKind::AlreadyExists => return Err(e),
            _ => {}
        }
        Ok(Self { dir, seen: HashSet::new(), refused: 0 })
    }

    /// Takes every request waiting (removing its file); frames that do not verify are counted
    /// and dropped.
    pub fn take(&mut self, codec: &Codec) -> Vec<Request> {
        let mut got = Vec::new();
        let Ok(entries) = std::fs::read_dir(&self.dir) else { return got };
        let mut files: Vec<PathBuf> = entries
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "frame"))
            .collect();
        files.sort();
        for path in files {
            let bytes = std::fs::read(&path).unwrap_or_default();
            let _ = std::fs::remove_file(&path);
            match codec.open_status(&bytes) {
                Ok((h, Status::Request(r))) if h.sender == TOOL_ID && self.seen.insert(h.instance) => {
                    got.push(r)
                }
                Ok(_) => {
                    self.refused += 1;
                    tracing::warn!(file = %path.display(), "refused a request: not a tool's, or replayed");
                }
                Err(e) => {
                    formation_link::protocol::note_ignored(
                        &mut self.refused,
                        "a steer request file",
                        &bytes,
                        &e,
                    );
                }
            }
        }
        got
    }

    /// Removes the mailbox (the run is over).
    pub fn remove(&self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_request_is_taken_once_and_a_forged_one_never() {
        let dir = tempfile::tempdir().unwrap();
        let run = RunId::new("steer-test").unwrap();
        let secret = RunSecret::generate().unwrap();
        secret.write_file(&dir.path().join("steer-test.secret")).unwrap();
        let mut mb = Mailbox::create(dir.path()).unwrap();
        let codec = Codec::new(run.tag(), &secret, formation_link::ids::COORDINATOR_ID, 1);
        let d = dir.path().to_path_buf();
        let tool = std::thread::spawn(move || send(&d, [1.0, 2.0], Duration::from_secs(5)));
        let mut got = Vec::new();
        for _ in 0..500 {
            got.extend(mb.take(&codec));
            if !got.is_empty() {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        assert_eq!(tool.join().unwrap().unwrap(), run);
        assert_eq!(got, vec![Request::Steer { target: [1.0, 2.0] }]);
        // A frame sealed with another secret is refused.
        let other = Codec::new(run.tag(), &RunSecret::generate().unwrap(), TOOL_ID, 9);
        let mut f = Vec::new();
        other.status(0, &Status::Request(Request::Steer { target: [0.0, 0.0] }), &mut f).unwrap();
        std::fs::write(mailbox(dir.path()).join("x.frame"), &f).unwrap();
        assert!(mb.take(&codec).is_empty());
        assert_eq!(mb.refused, 1);
    }
}
