#!/usr/bin/env bash
# Benchmarks. Usage: scripts/bench.sh NAME [--seed N] [--json] [more options]
#   NAME: sim | stereo | perception | depth | servo | servo_paper | grasp | harvest | record | faults | all
#   With --json the last line of stdout is one JSON object; plots and full results go to results/NAME/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
NAME="${1:-}"; [ -n "$NAME" ] || { sed -n '2,4p' "$0"; exit 2; }; shift
PICKER_QUIET=1 "$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
case "$NAME" in
  sim|stereo|perception|depth|servo|servo_paper|grasp|harvest|record|faults|all) ;;
  *) echo "bench.sh: unknown benchmark '$NAME' (sim, stereo, perception, depth, servo, servo_paper, grasp, harvest, record, faults, all)" >&2; exit 2 ;;
esac
exec python -m "picker_eval.bench.$NAME" "$@"
