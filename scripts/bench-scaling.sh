#!/usr/bin/env bash
# The multi-process runtime at scale: one launch per method of a team scenario cut to SPAN
# simulated seconds, every process pinned to two cores; mid-run (once a third of the steps are
# written) it samples every process's resident memory (VmRSS), open file descriptors
# (/proc/<pid>/fd) and the run's shared memory (/dev/shm files of the run's iceoryx2 prefix),
# then reports wall time, steps/s and those samples as markdown, with the load average before
# and after each run (the machine may be shared: read the load before trusting a number).
#
#   scripts/bench-scaling.sh [SCENARIO] [SPAN] [METHODS] [WAIT]
#   scripts/bench-scaling.sh configs/team100-grid.toml 1.0 penalty
#   scripts/bench-scaling.sh configs/team100-grid.toml 0.05 "lagrange projection"
#
# Defaults: configs/team100-grid.toml, 1.0 s, "penalty lagrange projection", ptb:20:5ms.
# Build first: cargo build --release -p formation (or set FORMATION_BIN).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${FORMATION_BIN:-$root/target/release/formation}
scenario=${1:-$root/configs/team100-grid.toml}
span=${2:-1.0}
methods=${3:-penalty lagrange projection}
wait=${4:-ptb:20:5ms}
[ -x "$bin" ] || { echo "build first: cargo build --release -p formation (or set FORMATION_BIN)" >&2; exit 2; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
cut=$tmp/$(basename "$scenario")
sed "s/^t_final = .*/t_final = $span/" "$scenario" > "$cut"
dt=$(sed -n 's/^dt = \(.*\)/\1/p' "$cut" | head -1)
steps=$(python3 -c "print(round($span / $dt))")

sample() { # run-id out-dir -> one line of numbers
  python3 - "$1" "$2" <<'PY'
import os, sys
run, out = sys.argv[1], sys.argv[2]
rss, fds = {"agent": [], "coordinator": []}, {"agent": [], "coordinator": []}
for pid in filter(str.isdigit, os.listdir("/proc")):
    try:
        cmd = open(f"/proc/{pid}/cmdline", "rb").read().split(b"\0")
    except OSError:
        continue
    if run.encode() not in cmd or len(cmd) < 2:
        continue
    role = cmd[1].decode(errors="replace")
    if role not in rss:
        continue
    try:
        kb = next(int(l.split()[1]) for l in open(f"/proc/{pid}/status") if l.startswith("VmRSS:"))
        rss[role].append(kb)
        fds[role].append(len(os.listdir(f"/proc/{pid}/fd")))
    except (OSError, StopIteration):
        pass
prefix = f"iox2_fm_{run}."
apparent = allocated = files = 0
for f in os.listdir("/dev/shm"):
    if f.startswith(prefix):
        st = os.stat(os.path.join("/dev/shm", f))
        apparent += st.st_size
        allocated += st.st_blocks * 512
        files += 1
a, c = rss["agent"], rss["coordinator"]
fa, fc = fds["agent"], fds["coordinator"]
mean = lambda v: sum(v) / len(v) if v else float("nan")
print(f"{len(a)} {mean(a)/1024:.1f} {max(a, default=0)/1024:.1f} {mean(c)/1024:.1f} "
      f"{min(fa, default=0)} {max(fa, default=0)} {max(fc, default=0)} "
      f"{files} {apparent/2**20:.1f} {allocated/2**20:.1f}")
PY
}

echo "scenario: $(basename "$scenario") cut to $span s ($steps steps of dt $dt, DP5: 6 stages each); wait $wait; 2 cores (taskset -c 0,1)"
echo
echo "| method | wall s | steps/s | stages/s | load before → after | agents sampled | agent RSS mean / max MiB | coordinator RSS MiB | fds per agent min–max | coordinator fds | /dev/shm files | /dev/shm MiB apparent / allocated |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
for m in $methods; do
  run=bench-$m-$$-$RANDOM
  run=${run:0:32}
  out=$tmp/$m
  before=$(cut -d' ' -f1 /proc/loadavg)
  taskset -c 0,1 "$bin" launch "$cut" --method "$m" --wait "$wait" --out "$out" --run "$run" -q --timeout 60 &
  launcher=$!
  sampled="- - - - - - - - - -"
  while kill -0 "$launcher" 2>/dev/null; do
    rows=$( (wc -l < "$out/trajectory.csv") 2>/dev/null || echo 0)
    if [ "$rows" -gt $((steps / 3)) ]; then sampled=$(sample "$run" "$out"); break; fi
    sleep 0.2
  done
  wait "$launcher" || true
  after=$(cut -d' ' -f1 /proc/loadavg)
  read -r na ra rmax rc fa fb fc nf sa sb <<< "$sampled"
  python3 - "$out/summary.json" "$m" "$before" "$after" "$na" "$ra" "$rmax" "$rc" "$fa" "$fb" "$fc" "$nf" "$sa" "$sb" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
m, before, after, na, ra, rmax, rc, fa, fb, fc, nf, sa, sb = sys.argv[2:]
w, n = s["wall_time_s"], s["steps"]
st = s["status"]
print(f"| {m}{'' if st == 'completed' else ' (' + st + ')'} | {w:.2f} | {n / w:.0f} | {6 * n / w:.0f} | {before} → {after} "
      f"| {na} | {ra} / {rmax} | {rc} | {fa}–{fb} | {fc} | {nf} | {sa} / {sb} |")
PY
done
