#!/usr/bin/env bash
# Regenerates the samples of docs/cli.md from what the commands print (bins/tests/cli_doc_samples.rs).
#
#   scripts/cli-samples.sh          # every marked sample: fast ones and whole runs, launches
#                                   # over LCM and the robot binary (needs liblcm-dev; minutes)
#   scripts/cli-samples.sh --no-lcm # all but the LCM ones (a minute; no liblcm-dev needed)
#   scripts/cli-samples.sh --fast   # only the samples CI compares (seconds)
#   scripts/cli-samples.sh --check  # compare instead of rewrite (what CI does, fast ones only)
#
# Release builds, so the runs' wall times are those a user sees.
set -euo pipefail
cd "$(dirname "$0")/.."

mode=all
case "${1:-}" in
  "") ;;
  --fast) mode=fast ;;
  --no-lcm) mode=no-lcm ;;
  --check) mode=check ;;
  *) echo "usage: $0 [--no-lcm|--fast|--check]" >&2; exit 2 ;;
esac

if [ "$mode" = check ]; then
  exec cargo test --release -p cotransport --test cli_doc_samples
fi
export COTRANSPORT_BLESS=1
if [ "$mode" = all ]; then
  # `launch` starts the robot binary found beside `cotransport`.
  cargo build --release -p robot --features lcm
  COTRANSPORT_SAMPLES_SLOW=1 COTRANSPORT_SAMPLES_LCM=1 \
    cargo test --release -p cotransport --features lcm --test cli_doc_samples
elif [ "$mode" = no-lcm ]; then
  COTRANSPORT_SAMPLES_SLOW=1 cargo test --release -p cotransport --test cli_doc_samples
else
  cargo test --release -p cotransport --test cli_doc_samples
fi
git --no-pager diff --stat -- docs/cli.md
