#!/usr/bin/env bash
# Record the graph into a rosbag2 bag (metadata.yaml v9 + zstd-chunked MCAP), until Ctrl-C.
# Usage: scripts/record.sh [-o bags/NAME] [--all | TOPIC...] [--exclude REGEX] [--overwrite]
#                          [--max-bag-size-mb N] [--use-sim-time]
#   Default output bags/rosbag2_<date-time>; default topics: all (including ones that appear later).
#   Ctrl-C / SIGTERM close the bag cleanly. After a crash (SIGKILL, power loss) run
#   scripts/bag_recover.sh BAG: it rebuilds the bag up to the last complete chunk (<= 1 s lost).
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
case "${1:-}" in -h|--help) sed -n '2,7p' "$0"; exit 0 ;; esac
[ -f "$ROOT/ros2_ws/install/.picker_build" ] || PICKER_QUIET=1 "$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
exec python -m picker_bag.recorder_node "$@"
