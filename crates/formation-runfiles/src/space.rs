//! The check that a run's trajectory fits on its file system before it starts.

use std::path::Path;

use formation_link::host::free_bytes;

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
