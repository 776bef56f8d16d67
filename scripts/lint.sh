#!/usr/bin/env bash
# The lints every commit keeps clean (not run by CI: a clippy pass is a second build of every
# crate, which CI's time does not allow). Run before committing.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
cargo clippy --workspace --all-targets --release -- -D warnings
