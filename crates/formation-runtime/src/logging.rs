//! One log file per process (`coordinator.log`, `agent-<k>.log`), filtered by `RUST_LOG`
//! (default: the caller's directives, e.g. `info` with a noisy transport library at `error`).
//! Every line is written through to the file at once, so
//! a process that is killed loses nothing it logged.

use std::fs::File;
use std::path::Path;
use std::sync::Mutex;

use anyhow::{Context, Result};

/// Installs the global subscriber writing to standard error (a process on another host, whose
/// launcher keeps the log: see [`crate::launch::Placement`]), filtered by `RUST_LOG` or else by
/// `default_filter`.
pub fn to_stderr(default_filter: &str) -> Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(filter(default_filter))
        .with_ansi(false)
        .with_writer(std::io::stderr)
        .try_init()
        .map_err(|e| anyhow::anyhow!("cannot install the logger: {e}"))
}

fn filter(default_filter: &str) -> tracing_subscriber::EnvFilter {
    tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default_filter))
}

/// Installs the global subscriber writing to `path` (appending), filtered by `RUST_LOG` or else
/// by `default_filter` (an `EnvFilter` directive string).
pub fn to_file(path: &Path, default_filter: &str) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        formation_runfiles::dir::ensure(dir)?;
    }
    let file: File = formation_runfiles::dir::append_private(path).context("cannot open the log file")?;
    tracing_subscriber::fmt()
        .with_env_filter(filter(default_filter))
        .with_ansi(false)
        .with_writer(Mutex::new(file))
        .try_init()
        .map_err(|e| anyhow::anyhow!("cannot install the logger: {e}"))?;
    Ok(())
}
