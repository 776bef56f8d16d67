//! Final sweep of a finished run's files.
//!
//! iceoryx2 removes a node's resources when the node is dropped, and
//! [`Liveness::cleanup_stale`] removes those of dead nodes. One file survives both: the
//! per-domain *global management segment* (`/dev/shm/<prefix>…_node.<version>.global_mgmt`,
//! 16 bytes holding a node counter), which iceoryx2 0.10 keeps for the lifetime of the domain
//! and offers no public API to remove. Since every run is its own domain (see
//! [`run_config`]), a launcher calls [`purge_run_files`] once all
//! processes of the run are gone.
//!
//! Where iceoryx2 0.10 keeps its files on Linux: shared memory in `/dev/shm/`, everything else
//! under the config's root path (default `/tmp/iceoryx2/`): `services/` (static service
//! configs), `nodes/<node id>/` (node details, service and port tags, monitor lock), and the
//! root itself (event sockets). Every file name starts with the domain prefix.

use std::path::{Path, PathBuf};

use iceoryx2::prelude::SemanticString;

use crate::liveness::{Liveness, LivenessError, NodeStatus};
use formation_link::ids::RunId;

use crate::naming::{file_prefix, run_config};

/// Where POSIX shared memory objects live on Linux.
pub const SHM_DIR: &str = "/dev/shm";

/// Errors of [`purge_run_files`].
#[derive(Debug, thiserror::Error)]
pub enum PurgeError {
    /// Some node of the run is still alive (or cannot be judged); nothing was removed.
    #[error("run {run} still has {count} live or unknown node(s); refusing to purge")]
    RunStillActive {
        /// The run.
        run: RunId,
        /// Number of nodes not known to be dead.
        count: usize,
    },
    /// Listing the nodes failed.
    #[error(transparent)]
    Liveness(#[from] LivenessError),
    /// Removing a file failed.
    #[error("removing {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
}

/// The iceoryx2 root directory of `run`'s configuration (normally `/tmp/iceoryx2`).
pub fn iceoryx2_root(run: &RunId) -> PathBuf {
    let config = run_config(run);
    let bytes = config.global.root_path().as_bytes();
    PathBuf::from(String::from_utf8_lossy(bytes).into_owned())
}

/// All files of `run` currently present in [`SHM_DIR`] and under [`iceoryx2_root`], found by
/// their name prefix ([`file_prefix`]).
pub fn run_files(run: &RunId) -> Vec<PathBuf> {
    let prefix = file_prefix(run);
    let mut out = Vec::new();
    scan(Path::new(SHM_DIR), &prefix, false, &mut out);
    scan(&iceoryx2_root(run), &prefix, true, &mut out);
    out
}

fn scan(dir: &Path, prefix: &str, recurse: bool, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let path = entry.path();
        let is_dir = entry.file_type().map(|t| t.is_dir()).unwrap_or(false);
        if is_dir {
            if recurse {
                scan(&path, prefix, true, out);
            }
        } else if entry.file_name().to_string_lossy().starts_with(prefix) {
            out.push(path);
        }
    }
}

/// Removes every remaining file of `run` (see [`run_files`]) and node directories left empty
/// by that. Refuses if any node of the run is not known to be dead, so call it after all
/// processes of the run have exited (and been `wait`ed for) and after
/// [`Liveness::cleanup_stale`]. Returns the removed paths.
pub fn purge_run_files(run: &RunId) -> Result<Vec<PathBuf>, PurgeError> {
    let nodes = Liveness::new(run).nodes()?;
    let active = nodes.iter().filter(|n| n.status != NodeStatus::Dead).count();
    if active > 0 {
        return Err(PurgeError::RunStillActive { run: run.clone(), count: active });
    }
    let files = run_files(run);
    let mut removed = Vec::new();
    for path in files {
        match std::fs::remove_file(&path) {
            Ok(()) => removed.push(path),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(source) => return Err(PurgeError::Io { path, source }),
        }
    }
    // Node directories are named by node id, not prefixed; remove those we emptied.
    for path in &removed {
        if let Some(parent) = path.parent() {
            let root = iceoryx2_root(run);
            if parent.starts_with(root.join("nodes")) && parent != root.join("nodes") {
                let _ = std::fs::remove_dir(parent); // fails harmlessly if not empty
            }
        }
    }
    Ok(removed)
}

/// A run whose files changed this recently may be starting (its first file exists before its
/// first node does): never swept as stale.
pub const STALE_AFTER: std::time::Duration = std::time::Duration::from_secs(30);

/// Purges the files of every run whose nodes are all dead (runs that crashed or were killed
/// before they could clean up): scans `/dev/shm` for this crate's file prefix. Runs with a live
/// node, and runs with a file changed within [`STALE_AFTER`] (they may be starting), are left
/// alone. Returns the runs purged.
pub fn purge_stale_runs() -> Vec<RunId> {
    let mut runs: Vec<RunId> = Vec::new();
    let mut recent: Vec<RunId> = Vec::new();
    let Ok(entries) = std::fs::read_dir(SHM_DIR) else { return runs };
    let marker = file_prefix(&RunId::new("x").expect("valid id"));
    let head = marker.trim_end_matches("x.");
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix(head) else { continue };
        let Some((id, _)) = rest.split_once('.') else { continue };
        if let Ok(run) = RunId::new(id) {
            let fresh = entry
                .metadata()
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_none_or(|age| age < STALE_AFTER);
            if fresh && !recent.contains(&run) {
                recent.push(run.clone());
            }
            if !runs.contains(&run) {
                runs.push(run);
            }
        }
    }
    runs.retain(|run| !recent.contains(run));
    runs.retain(|run| purge_run_files(run).is_ok_and(|removed| !removed.is_empty()));
    runs
}
