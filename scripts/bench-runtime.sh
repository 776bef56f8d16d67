#!/usr/bin/env bash
# Exchange rounds per second of the multi-process runtime, per method, against a bare iceoryx2
# all-to-all barrier with the same number of processes and the same wait strategy, in one run,
# every process pinned to two cores. Prints a markdown table.
#
#   scripts/bench-runtime.sh [WAIT]      (default ptb:20:5ms)
#
# A "round" of the runtime is one integration stage (DP5: six per step). Build first:
#   cargo build --release --workspace
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$root/target/release/formation
bar=$root/target/release/ipc-barrier
wait=${1:-ptb:20:5ms}
[ -x "$bin" ] && [ -x "$bar" ] || { echo "build first: cargo build --release --workspace" >&2; exit 2; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT

barrier() { # procs rounds -> rounds/s
  taskset -c 0,1 "$bar" --procs "$1" --rounds "$2" --wait "$wait" 2>/dev/null |
    sed -n 's/.*rounds_per_sec=\([0-9.]*\).*/\1/p'
}
runtime() { # scenario method -> "rounds/s wall_s"
  local out=$tmp/$2-$(basename "$1" .toml)
  taskset -c 0,1 "$bin" launch "$1" --method "$2" --wait "$wait" --out "$out" -q
  python3 - "$out/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
stages = s["steps"] * 6
print(f'{stages / s["wall_time_s"]:.0f} {s["wall_time_s"]:.3f}')
PY
}

echo "wait strategy: $wait; load average: $(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo "| agents | processes | bare barrier rounds/s | method | runtime rounds/s | barrier / runtime | run wall time |"
echo "|---|---|---|---|---|---|---|"
for case in "3 $root/configs/ch7-case1.toml 40000" "10 $root/configs/strip10.toml 10000"; do
  set -- $case
  n=$1; scenario=$2; rounds=$3
  procs=$((n + 1))
  b=$(barrier "$procs" "$rounds")
  for m in penalty lagrange projection; do
    read -r r w < <(runtime "$scenario" "$m")
    ratio=$(python3 -c "print(f'{$b / $r:.2f}')")
    echo "| $n | $procs | $b | $m | $r | $ratio | $w s |"
  done
done
