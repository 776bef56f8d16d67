#!/usr/bin/env bash
# scripts/concurrent-runs.sh [N] [METHOD] [T_FINAL]: N launches of chapter 7 case 1 at once
# (default 20, penalty, 10 s simulated), each compared byte for byte with `formation run`.
# Run it beside a compile (or any load) to check that load alone never breaks a run.
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-20}; method=${2:-penalty}; tf=${3:-10}
exe=target/release/formation
[ -x "$exe" ] || cargo build --release -p formation
work=$(mktemp -d /tmp/formation-concurrent-XXXXXX)
trap 'rm -rf "$work"' EXIT
sed "s/^t_final = .*/t_final = $tf/" configs/ch7-case1.toml > "$work/s.toml"
"$exe" run "$work/s.toml" --method "$method" -q --out "$work/ref"
start=$(date +%s.%N)
pids=()
for k in $(seq 1 "$n"); do
  "$exe" launch "$work/s.toml" --method "$method" --quiet --out "$work/run-$k" > "$work/run-$k.out" 2>&1 &
  pids+=($!)
done
fail=0
for k in $(seq 1 "$n"); do
  if ! wait "${pids[$((k-1))]}"; then
    echo "run $k: exit status $?"; cat "$work/run-$k.out"; fail=1; continue
  fi
  if ! cmp -s "$work/ref/trajectory.csv" "$work/run-$k/trajectory.csv"; then
    echo "run $k: trajectory differs from formation run"; fail=1
  fi
done
end=$(date +%s.%N)
printf '%d concurrent launches (%s, %s s simulated) in %.1f s, load average %s: %s\n' \
  "$n" "$method" "$tf" "$(awk "BEGIN{print $end - $start}")" "$(cut -d' ' -f1-3 /proc/loadavg)" \
  "$([ $fail -eq 0 ] && echo 'all completed, all identical to formation run' || echo FAILED)"
exit $fail
