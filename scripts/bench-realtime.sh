#!/usr/bin/env bash
# Real-time runs (`formation launch --clock realtime`) on two cores: 3, 10 and 30 agents with
# every controller at 100 Hz and 500 Hz, 100 agents at 50 Hz. Reports, from each run's
# summary.json (`comm`), the control instants run and missed (over every robot and the
# coordinator), the loop jitter (how late each instant woke: median over loops of their p50,
# worst p99, worst max) and the worst p99 data age over every link, as a markdown table.
#
# Method I (lagrange) throughout, the coordinated method: every robot → coordinator → every
# robot each period, 2n messages. Method II with the team configs' stiff springs (K_s = 1000 …
# 5000) is not stable under a 100 Hz zero-order hold (the sampled model diverges too), so its
# rows would end early for numerical reasons. max_age = 1 s, so that a loaded machine's stalls
# show as misses and jitter rather than as a robot taken for dead.
#
#   scripts/bench-realtime.sh [SECONDS]    (simulated = wall seconds per run, default 4)
#
# Build first: cargo build --release -p formation
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$root/target/release/formation
secs=${1:-4}
[ -x "$bin" ] || { echo "build first: cargo build --release -p formation" >&2; exit 2; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT

# scenario rate_hz -> one table row
bench() {
  local scenario=$1 hz=$2 name
  name=$(basename "$scenario" .toml)-$hz
  local period
  period=$(python3 -c "print(1 / $hz)")
  sed -e "s/^t_final = .*/t_final = $secs/" "$scenario" > "$tmp/$name.toml"
  printf '\n[control]\nperiod = %s\n\n[network]\nmax_age = 1.0\n' "$period" >> "$tmp/$name.toml"
  local load
  load=$(cut -d' ' -f1 /proc/loadavg)
  local status=0
  taskset -c 0,1 "$bin" launch "$tmp/$name.toml" --clock realtime --method lagrange --out "$tmp/$name" -q || status=$?
  python3 - "$tmp/$name/summary.json" "$hz" "$load" "$status" <<'PY'
import json, statistics, sys
s = json.load(open(sys.argv[1]))
hz, load, status = sys.argv[2], sys.argv[3], sys.argv[4]
c = s.get("comm")
if c is None:
    err = (s.get("error") or {}).get("message", "")
    print(f"| ? | {hz} Hz | {s['method']} | — | — | — | — | — | — | — | {s['status']} (exit {status}): {err} | {load} |")
    sys.exit(0)
loops = c["robots"] + ([c["coordinator"]] if c.get("coordinator") else [])
ticks = sum(l["ticks"] for l in loops)
miss = sum(l["deadline_misses"] for l in loops)
p50 = statistics.median(l["jitter_s"]["p50"] for l in loops) * 1e3
p99 = max(l["jitter_s"]["p99"] for l in loops) * 1e3
mx = max(l["jitter_s"]["max"] for l in loops) * 1e3
age = max((l["age_s"]["p99"] for l in c["links"]), default=0.0) * 1e3
n = len(c["robots"])
pct = 100.0 * miss / max(ticks, 1)
print(f"| {n} | {hz} Hz | {s['method']} | {ticks} | {miss} | {pct:.2f} % | {p50:.3f} | {p99:.3f} | {mx:.1f} | {age:.2f} | {s['status']} (exit {status}) | {load} |")
PY
}

echo "simulated (= wall) seconds per run: $secs; load average before: $(cut -d' ' -f1-3 /proc/loadavg); $(nproc) cores, runs pinned to cores 0,1"
echo
echo "| agents | control rate | method | instants | missed | missed % | jitter p50 (ms, median loop) | jitter p99 (ms, worst loop) | jitter max (ms) | data age p99 (ms, worst link) | status | load avg (1 min) at start |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
for n_cfg in "ch7-case2" "team10-v" "team30-ring"; do
  for hz in 100 500; do
    bench "$root/configs/$n_cfg.toml" "$hz"
  done
done
bench "$root/configs/team100-grid.toml" 50
