#!/usr/bin/env bash
# The runtime's per-stage round over Zenoh, on loopback and across network namespaces, against a
# bare Zenoh round of the same shape (zenoh-round: a router in the coordinator's place and three
# peers exchanging 128-byte payloads all-to-all, as Method II's agents do) and against iceoryx2
# (the runtime over iceoryx2, and the bare ipc-barrier); and ch7 case 1 under Method II, wall
# time, over each transport. One session, this machine, every process on cores 0,1. Prints a
# markdown table (docs/transports.md quotes it). A benchmark, not a test.
#
#   scripts/bench-zenoh.sh [ROUNDS]          (default 20000 bare rounds; needs root for netns)
#
# Build first: cargo build --release --workspace --features formation-bench/zenoh
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$root/target/release/formation
zr=$root/target/release/zenoh-round
bar=$root/target/release/ipc-barrier
rounds=${1:-20000}
for b in "$bin" "$zr" "$bar"; do
  [ -x "$b" ] || { echo "build first: cargo build --release --workspace --features formation-bench/zenoh ($b is missing)" >&2; exit 2; }
done
scenario=$root/configs/ch7-case1.toml
tmp=$(mktemp -d -p "$root/target"); trap 'rm -rf "$tmp"' EXIT
pin() { taskset -c 0,1 "$@"; }

# runtime TRANSPORT-ARGS... -> "round_us wall_s" of ch7 case 1 under Method II.
runtime() {
  local out=$tmp/rt-$RANDOM
  pin "$bin" launch "$scenario" --method penalty --out "$out" -q "$@" >/dev/null
  python3 - "$out/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
stages = {"euler": 1, "heun": 2, "rk3": 3, "rk4": 4, "dp5": 6}[s["integrator"]]
print(f'{s["wall_time_s"] * 1e6 / (s["steps"] * stages):.1f} {s["wall_time_s"]:.3f}')
PY
}

# bare_zenoh ENTER_COORD ENTER_PEER0 ENTER_PEER1 ENTER_PEER2 ADDR -> round_us (slowest peer)
bare_zenoh() {
  local ep="tcp/$5:$((20000 + RANDOM % 20000))" run="b$RANDOM" pids=() res=$tmp/bare-$RANDOM
  $1 taskset -c 0,1 "$zr" router --listen "$ep" --run "$run" & local router=$!
  for i in 0 1 2; do
    local enter=$2; [ "$i" -eq 1 ] && enter=$3; [ "$i" -eq 2 ] && enter=$4
    $enter taskset -c 0,1 "$zr" peer --connect "$ep" --index "$i" --peers 3 --rounds "$rounds" --run "$run" >>"$res" &
    pids+=($!)
  done
  for p in "${pids[@]}"; do wait "$p"; done
  wait "$router" || true
  printf '%.1f\n' "$(sed -n 's/.*round_us=\([0-9.]*\).*/\1/p' "$res" | sort -g | tail -1)"
}

ratio() { python3 -c "print(f'{$1 / $2:.2f}')"; }

echo "load average: $(cut -d' ' -f1-3 /proc/loadavg); $rounds bare rounds; runtime: ch7 case 1, Method II, $(nproc) cores"
echo
echo "| transport | where | bare round (µs) | runtime round (µs) | runtime / bare | ch7 case 1 II wall (s) |"
echo "|---|---|---|---|---|---|"
b=$(pin "$bar" --procs 3 --rounds "$rounds" 2>/dev/null | sed -n 's/.*rounds_per_sec=\([0-9.]*\).*/\1/p')
b=$(python3 -c "print(f'{1e6 / $b:.1f}')")
read -r r w < <(runtime --transport iceoryx2)
echo "| iceoryx2 | one host | $b (ipc-barrier) | $r | $(ratio "$r" "$b") | $w |"
b=$(bare_zenoh "" "" "" "" 127.0.0.1)
read -r r w < <(runtime --transport zenoh --plain-tcp)
echo "| zenoh | loopback | $b (zenoh-round) | $r | $(ratio "$r" "$b") | $w |"
if [ "$(id -u)" -eq 0 ]; then
  # Across namespaces: the same two, each process in its own namespace.
  export -f bare_zenoh runtime ratio pin
  export zr bin scenario tmp rounds
  "$root/scripts/netns-team.sh" 3 -- bash -c '
    set -euo pipefail
    . "$FORMATION_TEAM"
    v() { local n="ENTER_${1//-/_}"; echo "${!n}"; }
    b=$(bare_zenoh "$(v "$COORD_NS")" "$(v "$ROBOT_NS_0")" "$(v "$ROBOT_NS_1")" "$(v "$ROBOT_NS_2")" "$COORD_ADDR")
    read -r r w < <(runtime --transport zenoh --plain-tcp --hosts "$FORMATION_HOSTS")
    echo "| zenoh | network namespaces | $b (zenoh-round) | $r | $(ratio "$r" "$b") | $w |"
  ' 2>/dev/null
else
  echo "| zenoh | network namespaces | (needs root) | | | |"
fi
