#!/usr/bin/env bash
# Fuzz the wire decoders and scenario parsing (fuzz/, cargo-fuzz on nightly), one target at a
# time, each for SECONDS, under `nice`; prints per target the executions, the corpus size and the
# findings (crash, leak or timeout files libFuzzer wrote). Exit status 1 if anything was found.
#
#   scripts/fuzz.sh SECONDS [TARGET ...]     (targets: frame fixed blob scenario; default all)
#
# Needs `cargo +nightly` and cargo-fuzz (`cargo install cargo-fuzz`). The corpus grows in
# fuzz/corpus/<target>/ (the scenario target starts from configs/*.toml); findings land in
# fuzz/artifacts/<target>/. Neither is committed.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
[ $# -ge 1 ] || { sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
secs=$1; shift
case "$secs" in ''|*[!0-9]*) echo "error: SECONDS must be a whole number" >&2; exit 2 ;; esac
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(frame fixed blob scenario)
command -v cargo-fuzz >/dev/null || { echo "error: cargo-fuzz is missing: cargo install cargo-fuzz" >&2; exit 2; }

cd "$root/fuzz"
mkdir -p corpus/scenario
cp -n "$root"/configs/*.toml corpus/scenario/ 2>/dev/null || true
nice -n 10 cargo +nightly fuzz build --release
found=0
printf '| target | seconds | executions | exec/s | corpus | findings |\n|---|---|---|---|---|---|\n'
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t" "artifacts/$t"
  log=$(mktemp)
  before=$(find "artifacts/$t" -type f | wc -l)
  nice -n 10 cargo +nightly fuzz run --release "$t" "corpus/$t" -- \
    -max_total_time="$secs" -print_final_stats=1 -max_len=4096 >"$log" 2>&1 || true
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  after=$(find "artifacts/$t" -type f | wc -l)
  corpus=$(find "corpus/$t" -type f | wc -l)
  findings=$((after - before))
  if grep -q -E "^==[0-9]+==ERROR|panicked at|deadly signal" "$log"; then findings=$((findings > 0 ? findings : 1)); fi
  [ "$findings" -eq 0 ] || { found=1; grep -E "panicked at|ERROR|SUMMARY" "$log" | head -5 >&2; }
  printf '| %s | %s | %s | %s | %s | %s |\n' "$t" "$secs" "${execs:-?}" "${rate:-?}" "$corpus" "$findings"
  rm -f "$log"
done
exit "$found"
