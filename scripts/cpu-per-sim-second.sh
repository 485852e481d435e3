#!/usr/bin/env bash
# CPU time per simulated second of whole in-process runs (`cotransport run`), one table row per
# scenario: how the whole stack's cost grows with the team. The binary is a parameter so that two
# builds (e.g. main's beside a branch's) can be timed on the same scenario files in one session.
# CPU is user + system time of the process (GNU time), so it counts every thread.
#
#   scripts/cpu-per-sim-second.sh [--bin BIN] [--seconds T] [--seed S] SCENARIO...
#
# --seconds T replaces each scenario's time_limit by T (a copy in a temporary folder), so a run
# that would not finish quickly is timed over its first T simulated seconds. Default BIN:
# target/release/cotransport; default seed: 1.
set -euo pipefail
bin=target/release/cotransport
seconds=
seed=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --bin) bin=$2; shift 2 ;;
    --seconds) seconds=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    -*) echo "unknown option $1" >&2; exit 2 ;;
    *) break ;;
  esac
done
[[ $# -gt 0 ]] || { echo "usage: $0 [--bin BIN] [--seconds T] [--seed S] SCENARIO..." >&2; exit 2; }
[[ -x /usr/bin/time ]] || { echo "needs GNU time (/usr/bin/time)" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "| scenario | simulated s | CPU s | CPU ms per simulated s | × real time | outcome |"
echo "|---|---:|---:|---:|---:|---|"
for scenario in "$@"; do
  name=$(basename "$scenario" .toml)
  arg=$scenario
  if [[ -n $seconds ]]; then
    [[ -f $scenario ]] || { echo "--seconds needs scenario files, not built-in names: $scenario" >&2; exit 2; }
    arg=$tmp/$name.toml
    sed -E "s/^time_limit *=.*/time_limit = $seconds/" "$scenario" > "$arg"
  fi
  out=$tmp/$name-out
  /usr/bin/time -f '%U %S' -o "$tmp/time" "$bin" run "$arg" --seed "$seed" --out "$out" > "$tmp/stdout" 2> "$tmp/stderr" || true
  read -r user sys < <(tail -n 1 "$tmp/time")
  sim=$(grep -o '"end_time_s": *[0-9.eE+-]*' "$out/metrics.json" | grep -o '[0-9.eE+-]*$' || echo 0)
  outcome=$(grep -m1 -o 'success\|FAILURE' "$tmp/stdout" || echo "error")
  awk -v n="$name" -v sim="$sim" -v u="$user" -v s="$sys" -v o="$outcome" 'BEGIN {
    cpu = u + s;
    printf "| %s | %.0f | %.2f | %.2f | %.0f | %s |\n", n, sim, cpu, (sim > 0 ? 1000 * cpu / sim : 0), (cpu > 0 ? sim / cpu : 0), o }'
done
