#!/usr/bin/env bash
# The hardware-in-the-loop team (`cotransport launch SCENARIO --hil`, docs/hal.md *The HIL
# team*), measured: every robot as `cotransport-robot --hal can` in its real-time loop against
# its own rig process over CAN-over-UDP. One table row per launch: how it ended, path error
# max, completion, the robots' loop timing (worst over the team: jitter p99, p99.9, max,
# overruns), and for a `--fault` the robot's cause and the first zero wheel command observed
# after the injection. docs/runtime.md *The HIL team, measured* keeps the table. Real time
# (each launch as long as the run, up to its time limit) and load-sensitive: run it on an
# otherwise idle machine.
#
#   cargo build --release -p cotransport -p robot -p hil-rig \
#       --features cotransport/lcm,robot/lcm,hil-rig/lcm
#   scripts/launch-hil.sh [--bin-dir DIR] [--out DIR] [--only I,J,...]
#
# The launches: the paper's four experiments (seed 1); rect-square seeds 2–5 (with seed 1
# above, five seeds); rect-square with `--fault 1:KIND@push` for each KIND. Default BIN-DIR:
# target/release; OUT: a temporary folder, removed at the end; --only runs those rows only.
set -euo pipefail
bin_dir=target/release
out=
only=
while [[ $# -gt 0 ]]; do
  case "$1" in
    --bin-dir) bin_dir=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --only) only=",$2,"; shift 2 ;;
    *) echo "usage: $0 [--bin-dir DIR] [--out DIR] [--only I,J,...]" >&2; exit 2 ;;
  esac
done
for b in cotransport cotransport-world cotransport-organizer cotransport-robot cotransport-hil-bridge; do
  [[ -x $bin_dir/$b ]] || {
    echo "$bin_dir/$b missing: cargo build --release -p cotransport -p robot -p hil-rig --features cotransport/lcm,robot/lcm,hil-rig/lcm" >&2
    exit 1
  }
done
command -v python3 > /dev/null || { echo "needs python3 (to read the launches' outputs)" >&2; exit 1; }
if [[ -z $out ]]; then
  out=$(mktemp -d)
  trap 'rm -rf "$out"' EXIT
fi
mkdir -p "$out"
runs=(
  "rect-square --seed 1"
  "plus-sine --seed 1"
  "t-edgy --seed 1"
  "l-circle --seed 1"
  "rect-square --seed 2"
  "rect-square --seed 3"
  "rect-square --seed 4"
  "rect-square --seed 5"
  "rect-square --seed 1 --fault 1:panic@push"
  "rect-square --seed 1 --fault 1:error@push"
  "rect-square --seed 1 --fault 1:overrun@push"
  "rect-square --seed 1 --fault 1:rig-lost@push"
)
echo "| launch | run | outcome | path error max cm | completion s | loops: p99 / p99.9 / max µs, overruns (worst robot) | fault: cause; first zero after the injection |"
echo "|---:|---|---|---:|---:|---|---|"
for i in "${!runs[@]}"; do
  [[ -z $only || $only == *",$i,"* ]] || continue
  dir=$out/launch-$i
  # shellcheck disable=SC2206 # the run's words are the launcher's arguments
  args=(launch ${runs[$i]} --hil --bin-dir "$bin_dir" --out "$dir")
  RUST_LOG=warn "$bin_dir/cotransport" "${args[@]}" > "$out/launch-$i.stdout" 2> "$out/launch-$i.stderr" || true
  python3 - "$dir" "$i" "${runs[$i]}" <<'PY'
import json, sys
d, i, run = sys.argv[1:4]
try:
    m = json.load(open(f"{d}/metrics.json"))
    o = json.load(open(f"{d}/log.json"))["outcome"]
    h = json.load(open(f"{d}/hil.json"))
except (OSError, ValueError, KeyError) as e:
    print(f"| {i} | {run} | error | - | - | no outputs ({e}) | - |")
    sys.exit(0)
outcome = "success" if o["success"] else o["reason"][:90]
pe = f"{100 * m['path_error_max_m']:.2f}" if m.get("path_error_max_m") is not None else "-"
done = f"{m['completion_time_s']:.1f}" if m.get("completion_time_s") is not None else "-"
timings = [r["timing"] for r in h["robots"] if r and r.get("timing")]
def worst(k):
    v = [t[k] for t in timings if t.get(k) is not None]
    return f"{max(v):.0f}" if v else "-"
loops = "-"
if timings:
    loops = f"{worst('jitter_p99_us')} / {worst('jitter_p999_us')} / {worst('jitter_max_us')}, {max(t['overruns'] for t in timings)}"
f = h.get("fault")
fault = "-"
if f:
    z = f.get("zero")
    seen = f"{z['by']} {z['after_injection_ms']:.1f} ms" if z else "not observed"
    fault = f"{f.get('cause') or 'no cause recorded'}; {seen}"
print(f"| {i} | {run} | {outcome} | {pe} | {done} | {loops} | {fault} |")
PY
done
