//! What a run needs of this machine, checked before anything is created: file descriptors (each
//! connected iceoryx2 service holds several), shared memory in `/dev/shm` (iceoryx2 maps its
//! segments there; a process touching a page beyond the free space dies of SIGBUS, so a run that
//! cannot fit must be refused before it starts), and the permissions of the run's files.

use formation_link::ids::RunId;
use formation_link::protocol::wire::{MAX_FRAME, MAX_SMALL_FRAME};
use formation_link::transport::{CoordinatorPlan, TransportError, BLOB_CAPACITY, RECORD_CAPACITY};

use crate::naming::file_prefix;
use crate::purge::SHM_DIR;

/// File descriptors a process with `links` per-robot stage services in a team of `n` needs,
/// with margin. Measured at 100 agents (docs/runtime-scaling.md): about 11–13.5 per per-robot
/// service (its publish-subscribe and event services, the publisher's data segment, the
/// connection, the event socket), ≈ 50 for the shared services and the process itself; the
/// coordinator of Methods I and III (200 services) held 2 734.
pub fn fds_needed(links: usize, n: usize) -> u64 {
    (14 * links + n + 64) as u64
}

/// Raises the open-file limit and refuses when even the hard limit is too low for `links` stage
/// services in a team of `n`.
pub fn ensure_fds(role: &str, links: usize, n: usize) -> Result<(), TransportError> {
    formation_link::host::ensure_nofile(role, fds_needed(links, n)).map_err(TransportError::Resources)
}

/// Bytes of shared memory a run of this shape maps at most (the segments' apparent sizes): per
/// publisher, every subscriber's queue plus the borrowed and loaned samples, each sample with
/// iceoryx2's header; per service, its management segments.
pub fn shm_needed(plan: &CoordinatorPlan) -> u64 {
    const SAMPLE_OVERHEAD: u64 = 64;
    const SERVICE_OVERHEAD: u64 = 64 * 1024;
    let n = plan.n() as u64;
    let small = MAX_SMALL_FRAME as u64 + SAMPLE_OVERHEAD;
    let blob = MAX_FRAME as u64 + SAMPLE_OVERHEAD;
    let segment = |subscribers: u64, buffer: u64, size: u64| (subscribers * (buffer + 2) + 4) * size;
    let mut bytes = 0;
    let mut services = 3; // rec, status, ctl
    for &deg in &plan.degrees {
        bytes += segment(u64::from(deg) + 2, 8, small);
        services += 1;
    }
    if plan.downlinks {
        bytes += n * segment(2, 8, small);
        services += n;
    }
    bytes += n * segment(2, RECORD_CAPACITY as u64, small);
    bytes += n * segment(2, BLOB_CAPACITY as u64, blob);
    bytes += segment(n + 2, BLOB_CAPACITY as u64, blob);
    // Each channel is a publish-subscribe and an event service.
    bytes + 2 * services * SERVICE_OVERHEAD
}

/// Refuses a run whose shared memory would not fit in `/dev/shm`.
pub fn check_shm(plan: &CoordinatorPlan) -> Result<(), TransportError> {
    let need = shm_needed(plan);
    match formation_link::host::free_bytes(std::path::Path::new(SHM_DIR)) {
        Some(free) if free < need => Err(TransportError::Resources(format!(
            "a run of {} robots needs about {:.1} MiB of shared memory in {SHM_DIR}, which has {:.1} MiB free: \
             remove what fills it (`formation purge` removes the leftovers of crashed runs) or enlarge it \
             (`mount -o remount,size=<bytes> {SHM_DIR}` as root), then start again",
            plan.n(),
            need as f64 / (1 << 20) as f64,
            free as f64 / (1 << 20) as f64,
        ))),
        _ => Ok(()),
    }
}

/// Makes every file of `run` in `/dev/shm` readable and writable by its owner only. iceoryx2
/// 0.10 creates one per domain (the `…global_mgmt` node counter) with mode 0666, which let any
/// user of the machine make every later join of the run fail; every other file it creates is
/// already 0600. Each process calls this right after joining (a file created in between is
/// open to others for that instant).
pub fn restrict_run_files(run: &RunId) {
    use std::os::unix::fs::PermissionsExt;
    let prefix = file_prefix(run);
    let Ok(entries) = std::fs::read_dir(SHM_DIR) else { return };
    for e in entries.flatten() {
        if !e.file_name().to_string_lossy().starts_with(&prefix) {
            continue;
        }
        if let Ok(meta) = e.metadata() {
            if meta.permissions().mode() & 0o077 != 0 {
                let _ = std::fs::set_permissions(e.path(), std::fs::Permissions::from_mode(0o600));
            }
        }
    }
}
