#!/usr/bin/env bash
# scripts/chaos.sh N SEED: N launches, each hit by one seeded random fault (SIGKILL,
# SIGSTOP/SIGCONT of random length, or SIGTERM, on a random role or the launcher, at a random
# time, under a random method and scenario), each checked for what docs/reliability.md promises.
# Builds the release binary if needed; exits 1 if any iteration broke a promise.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -ne 2 ]; then
  echo "usage: scripts/chaos.sh N SEED   (e.g. scripts/chaos.sh 200 1)" >&2
  exit 2
fi
[ -x target/release/formation ] || cargo build --release -p formation
exec python3 scripts/chaos.py "$1" "$2"
