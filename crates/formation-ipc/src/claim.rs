//! One launch per run id on a host.
//!
//! Every run is its own iceoryx2 domain, named by its run id ([`crate::naming::file_prefix`]).
//! A second launch under the id of a live run would open the same services and break into the
//! first run (iceoryx2 then refuses one of its publishers, and the fault lands on an innocent
//! robot). A launcher therefore claims the id before it starts anything: an exclusive lock on a
//! file of the run's domain under iceoryx2's root, which the kernel releases however the
//! launcher ends, and which the run's final purge removes with the rest of its files.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Write};
use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
use std::path::PathBuf;

use formation_link::ids::RunId;
use formation_link::transport::TransportError;

use crate::naming::file_prefix;
use crate::purge::iceoryx2_root;

/// The claim of a run id: held while this value lives.
#[derive(Debug)]
pub struct RunIdClaim {
    _file: File,
}

/// The lock file of `run`'s id.
pub fn claim_path(run: &RunId) -> PathBuf {
    iceoryx2_root(run).join(format!("{}launch.lock", file_prefix(run)))
}

/// Claims `run`'s id on this host, or says which launch holds it.
pub fn claim_run_id(run: &RunId) -> Result<RunIdClaim, TransportError> {
    let path = claim_path(run);
    let io = |e: std::io::Error| {
        TransportError::Open(format!("cannot claim run id {run} ({}): {e}", path.display()))
    };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    // The file a launch locked may be removed by that launch's purge between our open and our
    // lock: then the lock is on a file nobody else will look at, so look again.
    for _ in 0..8 {
        let mut f = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .mode(0o600)
            .open(&path)
            .map_err(io)?;
        match f.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = f.take(128).read_to_string(&mut holder);
                let holder = match holder.trim() {
                    "" => String::new(),
                    h => format!(" ({h})"),
                };
                return Err(TransportError::InUse(format!(
                    "run id {run} is in use by a live run on this host{holder}: give another --run \
                     (or none, for a fresh one); the live run is not affected"
                )));
            }
            Err(TryLockError::Error(e)) => return Err(io(e)),
        }
        let same = match (f.metadata(), std::fs::metadata(&path)) {
            (Ok(a), Ok(b)) => a.ino() == b.ino() && a.dev() == b.dev(),
            _ => false,
        };
        if same {
            f.set_len(0).map_err(io)?;
            writeln!(f, "launcher pid {}", std::process::id()).map_err(io)?;
            return Ok(RunIdClaim { _file: f });
        }
    }
    Err(io(std::io::Error::other("its lock file keeps being replaced")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_live_claim_refuses_a_second_and_ends_with_its_holder() {
        let run = RunId::new(&format!("claimtest{}", std::process::id())).unwrap();
        let first = claim_run_id(&run).unwrap();
        let e = claim_run_id(&run).unwrap_err().to_string();
        assert!(e.contains("in use by a live run") && e.contains(&std::process::id().to_string()), "{e}");
        drop(first);
        let again = claim_run_id(&run).unwrap();
        // Removed by the run's purge while held: the next claim makes a new file.
        std::fs::remove_file(claim_path(&run)).unwrap();
        let other = claim_run_id(&run).unwrap();
        drop((again, other));
        let _ = std::fs::remove_file(claim_path(&run));
    }
}
