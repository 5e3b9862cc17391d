#!/usr/bin/env bash
# Bring the whole graph up, idle, for users who drive it themselves (ros2 topic pub, their own node).
# Usage: scripts/start_all.sh [--scenario S] [--seed N] [--controller C] [--global stereo|fixed|both]
#          [--realism ideal|lab|field] [--run RUN]
# Stop with scripts/stop_all.sh [--run RUN]. Start a harvest with: ros2 service call planner/start std_srvs/srv/Trigger
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SCENARIO=greenhouse_tomato; SEED=1; CONTROLLER=""; GLOBAL=""; REALISM=""; RUN="${PICKER_RUN:-manual}"
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) SCENARIO="${2:?}"; shift 2 ;;
    --seed) SEED="${2:?}"; shift 2 ;;
    --controller) CONTROLLER="${2:?}"; shift 2 ;;
    --global) GLOBAL="${2:?}"; shift 2 ;;
    --realism) REALISM="${2:?}"; shift 2 ;;
    --run) RUN="${2:?}"; shift 2 ;;
    -h|--help) sed -n '2,5p' "$0"; exit 0 ;;
    *) echo "start_all.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
# shellcheck source=lib/scenario.sh
source "$ROOT/scripts/lib/scenario.sh"  # the same defaults and parameter files as harvest.sh
scenario_defaults "$SCENARIO" || { echo "start_all.sh: unknown scenario '$SCENARIO'" >&2; exit 2; }
realism_profile || { echo "start_all.sh: unknown realism profile '$REALISM'" >&2; exit 2; }
case "$GLOBAL" in stereo|fixed|both) ;; *) echo "start_all.sh: unknown global source '$GLOBAL'" >&2; exit 2 ;; esac
[ -f "$ROOT/ros2_ws/install/.picker_build" ] || PICKER_QUIET=1 "$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
export PICKER_RUN="$RUN"
# The planner gets the scenario's layout (rows, not fruit), as in harvest.sh.
MAP=$(python -m picker_eval.scenario_map --scenario "$SCENARIO" --overrides "") || exit 2
read -r -a MAP_ARGS <<< "$MAP"
S="$ROOT/scripts/start_node.sh"
"$S" sim_bridge -p "scenario:=$SCENARIO" -p "seed:=$SEED" -p "realism:=$REALISM" > /dev/null
[ "$GLOBAL" != fixed ] && "$S" stereo_ripeness -p use_sim_time:=true "${STEREO_ARGS[@]}" > /dev/null
[ "$GLOBAL" != stereo ] && "$S" fixed_depth -p use_sim_time:=true "${FIXED_ARGS[@]}" > /dev/null
"$S" gripper -p use_sim_time:=true > /dev/null
"$S" arm_servo -p use_sim_time:=true -p "controller:=$CONTROLLER" > /dev/null
"$S" chassis_planner -p use_sim_time:=true -p "global_source:=$GLOBAL" "${MAP_ARGS[@]}" > /dev/null
echo "start_all.sh: graph '$RUN' up (logs in log/$RUN, domain ${ROS_DOMAIN_ID:-42}); stop with scripts/stop_all.sh --run $RUN"
