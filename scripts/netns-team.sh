#!/usr/bin/env bash
# A team of hosts on this machine: one network namespace per robot and one for the coordinator,
# joined by a bridge, each with its own mount namespace whose /dev/shm and /tmp are private (no
# shared-memory path between them), link-local addresses (169.254.0.0/16) on veths it creates.
# Runs COMMAND on this host with the team described, then removes everything it made (trap: on
# success, failure or signal). Needs root, `ip`, `unshare`, `nsenter`.
#
#   scripts/netns-team.sh [--prefix P] ROBOTS -- COMMAND [ARG ...]
#
# A checkout, a binary ($FORMATION) or the paths in FORMATION_NETNS_KEEP (colon-separated) that lie
# under /tmp are bound back into every namespace's private /tmp at the same paths.
#
# COMMAND sees FORMATION_HOSTS (a hosts file for `formation launch --hosts`), FORMATION_TEAM (a
# file of shell assignments: HUB, COORD_NS, COORD_ADDR, ROBOT_NS_<k>, ROBOT_ADDR_<k>, ENTER_<ns>),
# and FORMATION_NETNS_PREFIX. Inside a namespace, the robot's own veth is `eth0`; cutting robot k
# off is `ip -n "$ROBOT_NS_k" link set eth0 down`. Example (from the repository root):
#
#   scripts/netns-team.sh 3 -- sh -c 'target/release/formation launch configs/ch7-case2.toml \
#       --transport zenoh --plain-tcp --hosts "$FORMATION_HOSTS"'
#
# P (default fz<pid>) names every namespace (P-hub, P-c, P-r<k>), interface (P-prefixed on the
# bridge side) and the folder /run/formation-netns/P; at most 8 characters.
set -euo pipefail

usage() { awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit "${1:-0}"; }
prefix="fz$(($$ % 100000))"
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage 0 ;;
    --prefix) prefix=$2; shift 2 ;;
    *) break ;;
  esac
done
[ $# -ge 3 ] && [ "$2" = "--" ] || usage 2
robots=$1; shift 2
case "$robots" in ''|*[!0-9]*) echo "error: ROBOTS must be a number, got $robots" >&2; exit 2 ;; esac
[ "$robots" -ge 1 ] && [ "$robots" -le 500 ] || { echo "error: 1 ≤ ROBOTS ≤ 500" >&2; exit 2; }
[ ${#prefix} -le 8 ] || { echo "error: --prefix at most 8 characters" >&2; exit 2; }
[ "$(id -u)" -eq 0 ] || { echo "error: network namespaces need root" >&2; exit 77; }
for tool in ip unshare nsenter; do
  command -v "$tool" >/dev/null || { echo "error: $tool is missing (apt-get install iproute2 util-linux)" >&2; exit 77; }
done

rundir=/run/formation-netns/$prefix
hub=$prefix-hub
made_ns=()
made_mnt=()
rundir_bound=0

cleanup() {
  local status=$?
  trap - EXIT INT TERM
  set +e
  # Anything still running in a namespace of ours (the command should have reaped it all).
  for ns in "${made_ns[@]}"; do
    for pid in $(ip netns pids "$ns" 2>/dev/null); do kill -KILL "$pid" 2>/dev/null; done
  done
  for m in "${made_mnt[@]}"; do umount "$m" 2>/dev/null; rm -f "$m"; done
  for ns in "${made_ns[@]}"; do ip netns del "$ns" 2>/dev/null; done
  [ "$rundir_bound" -eq 1 ] && umount "$rundir" 2>/dev/null
  rm -rf "$rundir"
  rmdir /run/formation-netns 2>/dev/null
  exit "$status"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

mkdir -p "$rundir"
# A private mount point for the mount-namespace files (unshare --mount=FILE needs one).
mount --bind "$rundir" "$rundir"; rundir_bound=1
mount --make-private "$rundir"

ip netns add "$hub"; made_ns+=("$hub")
ip -n "$hub" link add "${prefix}br" type bridge
ip -n "$hub" link set "${prefix}br" up

# team.env appears whole (written aside, renamed once complete): a reader polling for it never
# sees half of it.
team=$rundir/team.env.part
hosts=$rundir/hosts.toml
: >"$team"
echo "HUB=$hub" >>"$team"
here=$(pwd)
# What must stay visible inside every namespace although it lives under the host's /tmp.
keep="$here"
[ -n "${FORMATION:-}" ] && keep="$keep:$(dirname "$(readlink -f "$FORMATION")")"
[ -n "${FORMATION_NETNS_KEEP:-}" ] && keep="$keep:$FORMATION_NETNS_KEEP"

# host_ns NS BRIDGE_SIDE_NAME ADDRESS: a namespace with eth0 on the bridge, its own /dev/shm and /tmp.
host_ns() {
  local ns=$1 side=$2 addr=$3 mnt=$rundir/$1.mnt
  ip netns add "$ns"; made_ns+=("$ns")
  ip -n "$hub" link add "$side" type veth peer name eth0 netns "$ns"
  ip -n "$hub" link set "$side" master "${prefix}br" up
  ip -n "$ns" link set lo up
  ip -n "$ns" addr add "$addr/16" dev eth0
  ip -n "$ns" link set eth0 up
  touch "$mnt"; made_mnt+=("$mnt")
  mkdir -p "$rundir/$1.keep"
  # The private /tmp hides whatever lives under the host's: the checkout, the binary
  # ($FORMATION) and the paths in $FORMATION_NETNS_KEEP (colon-separated) are bound back into
  # the namespace's view at the same paths, so a checkout in /tmp works as one elsewhere.
  KEEP="$keep" STASH="$rundir/$1.keep" unshare --mount="$mnt" --propagation private sh -c '
    set -e
    mount -t tmpfs -o mode=1777,size=512m fm-shm /dev/shm
    mount --bind /tmp "$STASH"
    mount -t tmpfs -o mode=1777 fm-tmp /tmp
    IFS=:
    for p in $KEEP; do
      case "$p" in /tmp/?*) ;; *) continue ;; esac
      rel=${p#/tmp/}
      [ -e "$STASH/$rel" ] || continue
      if [ -d "$STASH/$rel" ]; then mkdir -p "$p"; else mkdir -p "$(dirname "$p")"; : >"$p"; fi
      mount --bind "$STASH/$rel" "$p"
    done
    umount "$STASH"'
  echo "ENTER_${ns//-/_}=\"nsenter --net=/run/netns/$ns --mount=$mnt --wd=$here --\"" >>"$team"
}

# words NS: the command prefix that runs a command there, as a TOML list.
words() { printf '["nsenter", "--net=/run/netns/%s", "--mount=%s", "--wd=%s", "--"]' "$1" "$rundir/$1.mnt" "$here"; }

coord_ns=$prefix-c
coord_addr=169.254.100.1
host_ns "$coord_ns" "${prefix}c" "$coord_addr"
echo "COORD_NS=$coord_ns" >>"$team"; echo "COORD_ADDR=$coord_addr" >>"$team"
{
  echo "# Written by scripts/netns-team.sh: the team of namespaces $prefix-*."
  echo "[coordinator]"
  echo "address = \"$coord_addr\""
  echo "prefix = $(words "$coord_ns")"
} >"$hosts"
for ((k = 0; k < robots; k++)); do
  ns=$prefix-r$k
  addr=169.254.$((101 + k / 250)).$((1 + k % 250))
  host_ns "$ns" "${prefix}r$k" "$addr"
  echo "ROBOT_NS_$k=$ns" >>"$team"; echo "ROBOT_ADDR_$k=$addr" >>"$team"
  { echo; echo "[[agent]]"; echo "address = \"$addr\""; echo "prefix = $(words "$ns")"; } >>"$hosts"
done

# Every namespace routes to the coordinator over its eth0.
for ((k = 0; k < robots; k++)); do
  ip -n "$prefix-r$k" route get "$coord_addr" | grep -q "dev eth0" \
    || { echo "error: robot $k has no route to $coord_addr" >&2; exit 1; }
done
mv "$team" "$rundir/team.env"; team=$rundir/team.env
echo "netns-team: $robots robots + coordinator in namespaces $prefix-*, hosts file $hosts" >&2

FORMATION_HOSTS=$hosts FORMATION_TEAM=$team FORMATION_NETNS_PREFIX=$prefix "$@"
