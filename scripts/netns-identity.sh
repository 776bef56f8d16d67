#!/usr/bin/env bash
# The acceptance matrix of the Zenoh transport across network namespaces: chapter 7 cases 1–3
# under Methods I, II, III and team30-ring under II, each with one namespace per process
# (scripts/netns-team.sh) over mutual TLS, compared byte for byte with `formation run`.
# Prints one line per run and exits 1 if any differs. Needs root. (tests/netns.rs runs case 2
# under every method in CI; this is the whole matrix, about half an hour on two cores.)
#
#   scripts/netns-identity.sh [CASE ...]     (default: the whole matrix; e.g. ch7-case1:penalty)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${FORMATION_BIN:-$root/target/release/formation}
[ -x "$bin" ] || { echo "build first: cargo build --release -p formation" >&2; exit 2; }
cases=("$@")
if [ ${#cases[@]} -eq 0 ]; then
  for c in ch7-case1 ch7-case2 ch7-case3; do
    for m in lagrange penalty projection; do cases+=("$c:$m"); done
  done
  cases+=("team30-ring:penalty")
fi
work=$(mktemp -d -p "$root/target"); trap 'rm -rf "$work"' EXIT
# A CA and the team's certificate (valid for the coordinator's namespace address).
(
  cd "$work"
  printf 'subjectAltName=IP:169.254.100.1\nextendedKeyUsage=serverAuth,clientAuth\nbasicConstraints=CA:FALSE\n' >leaf.ext
  ec=(-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes)
  openssl req -x509 "${ec[@]}" -keyout ca.key -out ca.pem -days 2 -subj /CN=formation-ca 2>/dev/null
  openssl req "${ec[@]}" -keyout team.key -out team.csr -subj /CN=team 2>/dev/null
  openssl x509 -req -in team.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out team.pem -days 2 -extfile leaf.ext 2>/dev/null
)
tls="--tls-ca $work/ca.pem --tls-cert $work/team.pem --tls-key $work/team.key"
bad=0
for cm in "${cases[@]}"; do
  c=${cm%%:*}; m=${cm##*:}
  scenario=$root/configs/$c.toml
  n=$("$bin" robots "$scenario")
  mp=$work/mp-$c-$m; sp=$work/sp-$c-$m
  t0=$(date +%s.%N)
  "$root/scripts/netns-team.sh" "$n" -- bash -c \
    "exec taskset -c 0,1 $bin launch $scenario --method $m --transport zenoh --hosts \"\$FORMATION_HOSTS\" $tls --out $mp -q" \
    >/dev/null 2>"$work/err" || { echo "$c $m: the launch failed: $(tail -3 "$work/err")"; bad=1; continue; }
  t1=$(date +%s.%N)
  taskset -c 0,1 "$bin" run "$scenario" --method "$m" --out "$sp" -q
  if cmp -s "$mp/trajectory.csv" "$sp/trajectory.csv"; then verdict="byte-identical"; else verdict="DIFFERS"; bad=1; fi
  printf '%-12s %-10s %3d namespaces  %6.1f s  trajectory.csv %s (%s rows)\n' "$c" "$m" "$((n + 1))" \
    "$(python3 -c "print($t1 - $t0)")" "$verdict" "$(($(wc -l <"$sp/trajectory.csv") - 1))"
done
exit "$bad"
