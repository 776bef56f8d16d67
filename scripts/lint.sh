#!/usr/bin/env bash
# The lints every commit keeps clean, as `cargo clippy` runs them. CI makes the same check inside
# its one build (clippy's driver as the workspace's compiler, .ci/run says why); run this before
# committing to see the findings without a release build.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
cargo clippy --workspace --all-targets --release --features formation-bench/zenoh -- -D warnings
