#!/usr/bin/env bash
# Launch a multi-process run from the shell: one coordinator and one agent per robot, N taken
# from the scenario. Same job as `formation launch`, written out so every step is visible.
#
#   scripts/launch.sh <scenario.toml> [--method M] [--wait W] [--timeout S] [--out DIR]
#
# Outputs and logs go to DIR (default runs/<run id>/). Ctrl-C or SIGTERM stops every child;
# the script waits on all of them and exits with the coordinator's status.
# FORMATION_BIN overrides the binary (default target/release/formation, built if missing).
set -euo pipefail

usage() { sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'; exit "${1:-0}"; }
[ $# -ge 1 ] || usage 2
case "$1" in -h|--help) usage 0 ;; esac
scenario=$1; shift
[ -f "$scenario" ] || { echo "error: $scenario: no such scenario file" >&2; exit 2; }

root=$(cd "$(dirname "$0")/.." && pwd)
bin=${FORMATION_BIN:-$root/target/release/formation}
if [ ! -x "$bin" ]; then
  echo "building $bin ..." >&2
  (cd "$root" && cargo build --release -q -p formation)
fi

out="" ; pass=()
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=$2; shift 2 ;;
    --method|--wait|--timeout) pass+=("$1" "$2"); shift 2 ;;
    *) echo "error: unknown option $1" >&2; usage 2 ;;
  esac
done

n=$("$bin" robots "$scenario")            # validates the scenario, prints N
run="sh-$(date +%s)-$$"
out=${out:-runs/$run}
mkdir -p "$out"

pids=()
cleanup() {
  trap - INT TERM
  kill -TERM "${pids[@]}" 2>/dev/null || true
  wait "${pids[@]}" 2>/dev/null || true
  "$bin" purge --run "$run" >/dev/null 2>&1 || true
  exit 130
}
trap cleanup INT TERM

"$bin" coordinator --run "$run" --out "$out" "${pass[@]}" "$scenario" 2>>"$out/coordinator.log" &
pids+=($!)
for ((k = 0; k < n; k++)); do
  "$bin" agent --run "$run" --robot "$k" --log-dir "$out" "${pass[@]}" "$scenario" 2>>"$out/agent-$k.log" &
  pids+=($!)
done
echo "run $run: coordinator and $n agents started; logs in $out/" >&2

status=0
wait "${pids[0]}" || status=$?
for pid in "${pids[@]:1}"; do wait "$pid" || true; done
"$bin" purge --run "$run" >/dev/null || true   # what iceoryx2 keeps of the run
echo "results: $out/trajectory.csv, $out/summary.json (coordinator exit status $status)"
echo "logs:    $out/coordinator.log, $out/agent-<k>.log"
exit "$status"
