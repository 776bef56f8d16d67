#!/usr/bin/env bash
# A team across hosts from the shell: the coordinator and one agent per robot, each started
# through the command prefix its entry of HOSTS gives (`ssh robot3`, `ip netns exec robot3`),
# over Zenoh. Same job as `formation launch --transport zenoh --hosts HOSTS`, written out so
# every step is visible.
#
#   scripts/launch-hosts.sh HOSTS SCENARIO [--method M] [--out DIR] [--plain-tcp]
#                           [--tls-ca F --tls-cert F --tls-key F]
#
# One secret per run, drawn here and handed to every process on its standard input (ssh
# forwards it). Every process logs to its standard error, kept in DIR/<role>.log here. Exits with
# the coordinator's status. FORMATION_BIN overrides the binary (default target/release/formation).
set -euo pipefail

usage() { sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; exit "${1:-0}"; }
[ $# -ge 2 ] || usage 2
case "$1" in -h|--help) usage 0 ;; esac
hosts=$1; scenario=$2; shift 2
[ -f "$hosts" ] || { echo "error: $hosts: no such hosts file" >&2; exit 2; }
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${FORMATION_BIN:-$root/target/release/formation}
out=""; pass=(); proto=tcp
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=$2; shift 2 ;;
    --method) pass+=("$1" "$2"); shift 2 ;;
    --tls-ca|--tls-cert|--tls-key) pass+=("$1" "$(realpath "$2")"); proto=tls; shift 2 ;;
    --plain-tcp) pass+=("$1"); shift ;;
    *) echo "error: unknown option $1" >&2; usage 2 ;;
  esac
done

n=$("$bin" robots "$scenario")            # validates the scenario, prints N
# The hosts file, read once: the coordinator's endpoint, then one prefix per line (role order).
mapfile -t plan < <(python3 - "$hosts" "$n" "$proto" <<'PY'
import shlex, sys, tomllib
h = tomllib.load(open(sys.argv[1], "rb")); n = int(sys.argv[2])
agents = h.get("agent", [])
if len(agents) != n:
    sys.exit(f"error: {sys.argv[1]} lists {len(agents)} agents; the scenario has {n} robots")
words = lambda e: (e.get("prefix", "").split() if isinstance(e.get("prefix", ""), str) else e["prefix"])
print(f'{sys.argv[3]}/{h["coordinator"]["address"]}:{h.get("port", 7447)}')
for e in [h["coordinator"]] + agents:
    print(shlex.join(words(e)))
PY
)
endpoint=${plan[0]}
run="sh-$(date +%s)-$$"
out=$(realpath -m "${out:-runs/$run}")
mkdir -p "$out"
secret=$(od -An -N32 -tx1 /dev/urandom | tr -d ' \n')

pids=()
cleanup() {
  trap - INT TERM
  kill -TERM "${pids[@]}" 2>/dev/null || true
  wait "${pids[@]}" 2>/dev/null || true
  exit 130
}
trap cleanup INT TERM

common=(--run "$run" --transport zenoh --secret-stdin --log-stderr "${pass[@]}")
# shellcheck disable=SC2086 # a prefix is words
echo "$secret" | ${plan[1]} "$bin" coordinator "$scenario" --out "$out" --listen "$endpoint" "${common[@]}" \
  2>>"$out/coordinator.log" &
pids+=($!)
for ((k = 0; k < n; k++)); do
  # shellcheck disable=SC2086
  echo "$secret" | ${plan[$((k + 2))]} "$bin" agent "$scenario" --robot "$k" --log-dir "$out" \
    --connect "$endpoint" "${common[@]}" 2>>"$out/agent-$k.log" &
  pids+=($!)
done
echo "run $run: coordinator ($endpoint) and $n agents started; logs in $out/" >&2

status=0
wait "${pids[0]}" || status=$?
for pid in "${pids[@]:1}"; do wait "$pid" || true; done
echo "results: $out/trajectory.csv, $out/summary.json (coordinator exit status $status)"
echo "logs:    $out/coordinator.log, $out/agent-<k>.log"
exit "$status"
