#!/usr/bin/env bash
# The robot-loss property over LCM: 20 launches of rect-square — 5 plain, 15 with
# `--kill-robot N@push` spread over N = 0..3 (4, 4, 4, 3) — each printed as a table row: how it
# ended (completed; a standstill naming why; or neither: a time limit, a process exit) and, for
# a launch that lost a robot and did not complete, how long after the kill it stopped (the
# property: at most 60 s). docs/reliability.md keeps the table. Slow (a launch runs in real
# time, up to the 500 s limit) and load-sensitive: run it on an otherwise idle machine.
#
#   cargo build --release -p robot --features lcm -p cotransport --features lcm
#   scripts/launch-robot-loss.sh [--bin-dir DIR] [--out DIR] [--seed S] [--only I,J,...]
#
# Default BIN-DIR: target/release; OUT: a temporary folder, removed at the end (each launch's
# folder holds its whole log); seed: the scenario's; --only runs just the launches of those
# table rows (to redo some).
set -euo pipefail
bin_dir=target/release
out=
seed=()
only=
while [[ $# -gt 0 ]]; do
  case "$1" in
    --bin-dir) bin_dir=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --seed) seed=(--seed "$2"); shift 2 ;;
    --only) only=",$2,"; shift 2 ;;
    *) echo "usage: $0 [--bin-dir DIR] [--out DIR] [--seed S] [--only I,J,...]" >&2; exit 2 ;;
  esac
done
for b in cotransport cotransport-world cotransport-organizer cotransport-robot; do
  [[ -x $bin_dir/$b ]] || {
    echo "$bin_dir/$b missing: cargo build --release -p robot --features lcm -p cotransport --features lcm" >&2
    exit 1
  }
done
command -v python3 > /dev/null || { echo "needs python3 (to read the launches' logs)" >&2; exit 1; }
if [[ -z $out ]]; then
  out=$(mktemp -d)
  trap 'rm -rf "$out"' EXIT
fi
mkdir -p "$out"
kills=(none none none none none 0 0 0 0 1 1 1 1 2 2 2 2 3 3 3)
echo "| launch | robot lost | outcome | why | end s | kill → stop s |"
echo "|---:|---|---|---|---:|---:|"
for i in "${!kills[@]}"; do
  [[ -z $only || $only == *",$i,"* ]] || continue
  k=${kills[$i]}
  dir=$out/launch-$i
  args=(launch rect-square "${seed[@]}" --bin-dir "$bin_dir" --out "$dir")
  [[ $k == none ]] || args+=(--kill-robot "$k@push")
  RUST_LOG=warn "$bin_dir/cotransport" "${args[@]}" > "$out/launch-$i.stdout" 2> "$out/launch-$i.stderr" || true
  # The launcher says when it killed the robot (world time, s).
  # (The log may be coloured: its escape sequences are stripped first.)
  killed=$(sed 's/\x1b\[[0-9;]*m//g' "$out/launch-$i.stderr" | grep -a "killing its robot" | grep -oE '(^| )t=[0-9.]+' | tr -d ' ' | head -1 | cut -d= -f2 || true)
  python3 - "$dir/log.json" "$i" "$k" "${killed:-}" <<'PY'
import json, sys
path, i, k, killed = sys.argv[1:5]
try:
    o = json.load(open(path))["outcome"]
except (OSError, ValueError, KeyError) as e:
    print(f"| {i} | {k} | error | no log ({e}) | - | - |")
    sys.exit(0)
reason = o["reason"]
# The run's typed end (runlog/src/run_end.rs): a standstill names why, unless it is the
# robots' no-progress rule, which names no cause.
end_kind = o["end"]["kind"]
stand = o["end"].get("reason", {})
if o["success"]:
    outcome = "completed"
elif end_kind == "standstill" and "NoProgress" not in stand:
    outcome = "named"
else:
    outcome = "not named"
end = o["end_time"]
after = "-"
if killed and not o["success"]:
    after = f"{end - float(killed):.1f}"
print(f"| {i} | {k} | {outcome} | {reason[:140]} | {end:.1f} | {after} |")
PY
done
