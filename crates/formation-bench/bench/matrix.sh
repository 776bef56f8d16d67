#!/bin/bash
# Interleaved benchmark: for each repetition, run every strategy once (reduces drift bias
# from the varying load of other processes on this shared 2-core machine).
# usage: matrix.sh N REPS "STRATEGIES" ROUNDS_FAST ROUNDS_BLOCK ROUNDS_SPIN [extra args]
B=${IPC_BARRIER:-/work/target-ipc/release/ipc-barrier}
N=$1; REPS=$2; STRATS=$3; RF=$4; RB=$5; RS=$6; shift 6
for rep in $(seq 1 $REPS); do
  for S in $STRATS; do
    case $S in spin*) R=$RS;; block) R=$RB;; *) R=$RF;; esac
    load=$(cut -d' ' -f1 /proc/loadavg)
    line=$(timeout 300 taskset -c 0,1 $B --procs $N --rounds $R --wait $S --round-timeout 60s "$@" 2>&1 | grep SUMMARY)
    echo "N=$N wait=$S R=$R extra=[$*] rep=$rep load=$load :: $line"
  done
done
