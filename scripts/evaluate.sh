#!/usr/bin/env bash
# Offline report of a recorded run (no ROS graph): BAG/report/{metrics.json, *.png, report.html}.
# Usage: scripts/evaluate.sh BAG [--quiet]
#   Exit 0 with the report's path; exit 2 with one line for a missing, interrupted, truncated or corrupt
#   bag (an existing report is left untouched).
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
case "${1:-}" in ""|-h|--help) sed -n '2,5p' "$0"; exit 0 ;; esac
[ -f "$ROOT/ros2_ws/install/.picker_build" ] || PICKER_QUIET=1 "$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
exec python -m picker_eval.evaluate "$@"
