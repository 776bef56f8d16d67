//! Helpers shared by the end-to-end tests: paths of the repository's configs and of the built
//! `formation` binary.

use std::path::PathBuf;

/// Repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ has a parent").to_path_buf()
}

/// A file under `configs/`.
pub fn config(name: &str) -> PathBuf {
    repo().join("configs").join(name)
}
