#!/usr/bin/env bash
# Start one node of the graph as its own process with its parameter file.
# Usage: scripts/start_node.sh [--fg | --respawn | --required] [--run RUN] NODE [extra ros args...]
#   NODE: sim_bridge | stereo_ripeness | fixed_depth | arm_servo | gripper | chassis_planner | recorder | player
#         | fleet_coordinator | robot_description | markers | foxglove_bridge
#   Background (default): log in log/RUN/NODE.log, pid in log/RUN/NODE.pid; prints the pid. rcl's own log
#   files go to log/RUN/ros (ROS_LOG_DIR).
#   --fg: run in the foreground (Ctrl-C stops it).  RUN defaults to $PICKER_RUN or "manual".
#   --respawn: run it under the run's supervisor (started with the first such node; picker_supervisor),
#   which starts it again when it dies (back-off, a respawn limit; deaths and restarts on
#   supervisor/events and diagnostics, log in log/RUN/supervisor.log). --required: supervised, not
#   respawned, and its end stops the run's whole graph (the simulator: it is the world).
#   Parameters: config/NODE.yaml if present, then extra args, e.g.  -p controller:=mehta_tsmc
#   Nodes run in the repository root: relative paths (-p output:=bags/NAME) and the recorder's default
#   output (bags/rosbag2_<date-time>) land in its bags/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
die() { echo "start_node.sh: $*" >&2; exit 2; }
FG=0; RUN="${PICKER_RUN:-manual}"; SUPERVISE=0; RESPAWN=0; REQUIRED=0
while [ $# -gt 0 ]; do
  case "$1" in
    --fg) FG=1; shift ;;
    --respawn) SUPERVISE=1; RESPAWN=1; shift ;;
    --required) SUPERVISE=1; REQUIRED=1; shift ;;
    --run) RUN="${2:?--run needs a name}"; shift 2 ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) break ;;
  esac
done
NODE="${1:-}"; [ -n "$NODE" ] || die "which node? (try --help)"; shift
# HEARTBEAT: a topic the node publishes at all times (the supervisor restarts a node silent on it for long).
HEARTBEAT=""
case "$NODE" in
  sim_bridge) PKG=picker_sim ;;
  stereo_ripeness|fixed_depth) PKG=picker_perception ;;
  arm_servo) PKG=picker_control; HEARTBEAT=arm/servo_state ;;
  gripper) PKG=picker_control; HEARTBEAT=gripper/state ;;
  chassis_planner) PKG=picker_planning; HEARTBEAT=planner/status ;;
  recorder|player) PKG=picker_bag ;;
  fleet_coordinator) PKG=picker_fleet ;;
  robot_description|markers|foxglove_bridge) PKG=picker_viz ;;
  *) die "unknown node '$NODE' (sim_bridge, stereo_ripeness, fixed_depth, arm_servo, gripper, chassis_planner, recorder, player, fleet_coordinator, robot_description, markers, foxglove_bridge)" ;;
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
LOGDIR="$ROOT/log/$RUN"; mkdir -p "$LOGDIR"
export ROS_LOG_DIR="$LOGDIR/ros"
if [ "$FG" = 1 ]; then
  [ "$SUPERVISE" = 0 ] || die "--fg runs the node in this terminal: it cannot be supervised (--respawn, --required)"
  exec "$EXE" "${ARGS[@]}"
fi
# shellcheck source=lib/procs.sh
source "$ROOT/scripts/lib/procs.sh"
if alive_pidfile "$LOGDIR/$NODE.pid"; then
  die "$NODE already runs in run '$RUN' (pid $(cat "$LOGDIR/$NODE.pid")); scripts/stop_all.sh --run $RUN stops it"
fi
if [ "$SUPERVISE" = 1 ]; then
  flags=(); [ "$RESPAWN" = 1 ] || flags+=(--no-respawn); [ "$REQUIRED" = 1 ] && flags+=(--required)
  [ -n "$HEARTBEAT" ] && flags+=(--heartbeat "$HEARTBEAT")
  rm -f "$LOGDIR/$NODE.pid"
  python -m picker_supervisor.run_files "$LOGDIR" "$NODE" "${flags[@]}" -- "$EXE" "${ARGS[@]}" \
    || die "cannot write the supervisor spec of $NODE"
  # One supervisor per run: started by the first supervised node (the lock keeps it to one).
  exec {lock}> "$LOGDIR/.supervisor.lock"
  flock "$lock"
  if ! alive_pidfile "$LOGDIR/supervisor.pid"; then
    SUP="$ROOT/ros2_ws/install/picker_supervisor/lib/picker_supervisor/supervisor"
    [ -x "$SUP" ] || die "no executable $SUP (run scripts/setup.sh)"
    setsid "$SUP" --ros-args -p "run_dir:=$LOGDIR" >> "$LOGDIR/supervisor.log" 2>&1 < /dev/null {lock}>&- &
    echo $! > "$LOGDIR/supervisor.pid"
  fi
  exec {lock}>&-
  for _ in $(seq 1 300); do  # the supervisor polls its specs every 0.3 s: 30 s is generous
    alive_pidfile "$LOGDIR/$NODE.pid" && { cat "$LOGDIR/$NODE.pid"; exit 0; }
    alive_pidfile "$LOGDIR/supervisor.pid" || die "the supervisor of run '$RUN' exited (log/$RUN/supervisor.log)"
    sleep 0.1
  done
  die "the supervisor did not start $NODE within 30 s (log/$RUN/supervisor.log)"
fi
setsid "$EXE" "${ARGS[@]}" > "$LOGDIR/$NODE.log" 2>&1 < /dev/null &
echo $! > "$LOGDIR/$NODE.pid"
echo $!
