#!/usr/bin/env bash
# The project's test command (the README's and CI's): set up if needed, lint, run every test tier.
# Usage: scripts/test.sh [--unit] [extra pytest args]
#   --unit   pure tests only (no ROS graph), ~1 min
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PICKER_QUIET=1 ./scripts/setup.sh
# shellcheck source=/dev/null
source scripts/env.sh
paths=(tests)
if [ "${1:-}" = --unit ]; then shift; paths=(tests/unit); fi
echo "test.sh: ruff check"
ruff check --quiet . || { echo "test.sh: ruff found problems (above)" >&2; exit 1; }
echo "test.sh: mypy (pure packages; bag, evaluation and compat tools)"
mypy --no-error-summary ros2_ws/src/picker_core/picker_core sim/picker_world ros2_ws/src/picker_bag/picker_bag \
    ros2_ws/src/picker_eval/picker_eval compat/picker_compat/picker_compat \
  || { echo "test.sh: mypy found problems (above)" >&2; exit 1; }
echo "test.sh: pytest ${paths[*]} $*"
set +e
python -m pytest "${paths[@]}" -q -p no:cacheprovider "$@"
rc=$?
set -e
# pytest exits 5 when nothing was collected: that is a failure here, not a pass.
[ "$rc" = 5 ] && { echo "test.sh: no tests were collected" >&2; exit 1; }
exit "$rc"
