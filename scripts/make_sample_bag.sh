#!/usr/bin/env bash
# Regenerate the committed sample bag bags/samples/load_small (used by the graph test test_replay.py):
# the synthetic robot load (picker_eval.bench.load_publisher --small: 320x240 images at 10 Hz, /tf and
# joint_states at 100 Hz, ...) recorded by the recorder for 3 s on a private DDS domain.
# Usage: scripts/make_sample_bag.sh [OUT]   (default bags/samples/load_small; replaced if it exists)
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="${1:-$ROOT/bags/samples/load_small}"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
# shellcheck source=lib/domain.sh
source "$ROOT/scripts/lib/domain.sh"
claim_domain 20 100 || exit 1  # held until this script and its nodes have exited
TMP=$(mktemp -d)
python -m picker_bag.recorder_node -o "$OUT" --all --overwrite --exclude '^/(rosout|parameter_events)$' \
  > "$TMP/recorder.log" 2>&1 &
REC=$!
trap 'kill -INT $REC 2>/dev/null || true' EXIT
python -m picker_eval.bench.load_publisher --small --duration 3 --seed 0 --counts "$TMP/published.json"
kill -INT $REC
wait $REC
trap - EXIT
cat "$TMP/published.json"
tail -n 1 "$TMP/recorder.log"
rm -rf "$TMP"
du -sh "$OUT"
