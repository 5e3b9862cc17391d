#!/usr/bin/env bash
# Start one node of the graph as its own process with its parameter file.
# Usage: scripts/start_node.sh [--fg] [--run RUN] NODE [extra ros args...]
#   NODE: sim_bridge | stereo_ripeness | fixed_depth | arm_servo | gripper | chassis_planner | recorder | player
#   Background (default): log in log/RUN/NODE.log, pid in log/RUN/NODE.pid; prints the pid.
#   --fg: run in the foreground (Ctrl-C stops it).  RUN defaults to $PICKER_RUN or "manual".
#   Parameters: config/NODE.yaml if present, then extra args, e.g.  -p controller:=mehta_tsmc
#   Nodes run in the repository root: relative paths (-p output:=bags/NAME) and the recorder's default
#   output (bags/rosbag2_<date-time>) land in its bags/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
die() { echo "start_node.sh: $*" >&2; exit 2; }
FG=0; RUN="${PICKER_RUN:-manual}"
while [ $# -gt 0 ]; do
  case "$1" in
    --fg) FG=1; shift ;;
    --run) RUN="${2:?--run needs a name}"; shift 2 ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) break ;;
  esac
done
NODE="${1:-}"; [ -n "$NODE" ] || die "which node? (try --help)"; shift
case "$NODE" in
  sim_bridge) PKG=picker_sim ;;
  stereo_ripeness|fixed_depth) PKG=picker_perception ;;
  arm_servo|gripper) PKG=picker_control ;;
  chassis_planner) PKG=picker_planning ;;
  recorder|player) PKG=picker_bag ;;
  *) die "unknown node '$NODE' (sim_bridge, stereo_ripeness, fixed_depth, arm_servo, gripper, chassis_planner, recorder, player)" ;;
esac
[ -f "$ROOT/ros2_ws/install/.picker_build" ] || PICKER_QUIET=1 "$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
EXE="$ROOT/ros2_ws/install/$PKG/lib/$PKG/$NODE"
[ -x "$EXE" ] || die "no executable $EXE (run scripts/setup.sh)"
ARGS=(--ros-args)
[ -f "$ROOT/config/$NODE.yaml" ] && ARGS+=(--params-file "$ROOT/config/$NODE.yaml")
ARGS+=("$@")
if [ "$FG" = 1 ]; then exec "$EXE" "${ARGS[@]}"; fi
LOGDIR="$ROOT/log/$RUN"; mkdir -p "$LOGDIR"
if [ -f "$LOGDIR/$NODE.pid" ] && kill -0 "$(cat "$LOGDIR/$NODE.pid")" 2>/dev/null; then
  die "$NODE already runs in run '$RUN' (pid $(cat "$LOGDIR/$NODE.pid")); scripts/stop_all.sh --run $RUN stops it"
fi
setsid "$EXE" "${ARGS[@]}" > "$LOGDIR/$NODE.log" 2>&1 < /dev/null &
echo $! > "$LOGDIR/$NODE.pid"
echo $!
