#!/usr/bin/env bash
# Rebuild a valid bag from an interrupted recording (recorder killed, power loss): keeps every complete
# chunk (the recorder closes one at least every second), writes a new .mcap + metadata.yaml.
# Usage: scripts/bag_recover.sh BAG [-o OUT]
#   In place: the damaged file is kept as BAG/<name>.mcap.damaged. With -o OUT, BAG is left untouched.
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
case "${1:-}" in ""|-h|--help) sed -n '2,5p' "$0"; exit 0 ;; esac
[ -f "$ROOT/ros2_ws/install/.picker_build" ] || PICKER_QUIET=1 "$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
exec python -m picker_bag.recover "$@"
