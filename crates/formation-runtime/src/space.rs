//! Free space on a file system, and the check that a run's trajectory fits before it starts.

use std::path::Path;

/// Free bytes of the file system holding `path`, for an unprivileged writer; `None` if it
/// cannot be asked.
#[allow(unsafe_code)] // statvfs
pub fn free_bytes(path: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(path.as_os_str().as_bytes()).ok()?;
    // SAFETY: statvfs only writes into the struct we own; the path is a valid C string.
    let mut s: libc::statvfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::statvfs(c.as_ptr(), &mut s) } != 0 {
        return None;
    }
    Some(s.f_bavail as u64 * s.f_frsize as u64)
}

/// Bytes of trajectory.csv for `steps` steps of a team of `n` at most: a row per step and the
/// initial one, each cell at most 24 characters and a separator (shortest round-trip floats),
/// per robot its position, velocity and heading, and the time, target and metric columns.
pub fn trajectory_bytes(steps: u64, n: usize) -> u64 {
    let cells = 1 + 5 * n as u64 + 8;
    (steps + 1) * cells * 25
}

/// Refuses a run whose trajectory could not fit in `dir`'s file system (checked after `dir`
/// exists, before any step).
pub fn check_output_space(dir: &Path, steps: u64, n: usize) -> anyhow::Result<()> {
    let need = trajectory_bytes(steps, n);
    match free_bytes(dir) {
        Some(free) if free < need => anyhow::bail!(
            "the trajectory of {steps} steps of {n} robots needs up to {:.1} MiB in {}, which has {:.1} MiB \
             free: free some space, write elsewhere (--out), or take fewer steps (a larger dt or a \
             shorter t_final)",
            need as f64 / (1 << 20) as f64,
            dir.display(),
            free as f64 / (1 << 20) as f64
        ),
        _ => Ok(()),
    }
}
