# Source me:  source scripts/env.sh   (bash or zsh)
# Gives a shell with the project's venv, the ros2_ws overlay and the DDS settings of this project.
# Defaults (override by exporting before sourcing):
#   ROS_DOMAIN_ID=42                         private DDS domain of this shell
#   ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST  nothing leaves the machine; set SUBNET (and
#                                            PICKER_DDS_PROFILE=none) to open a run to the LAN
#   PICKER_DDS_PROFILE=config/fastdds.xml    large shared-memory segments for image topics
#   ROS_LOG_DIR=log/$PICKER_RUN/ros          rcl's own log files (PICKER_RUN defaults to manual), beside
#                                            the run's node logs instead of under the home directory
if [ -n "${BASH_SOURCE:-}" ]; then _picker_here="${BASH_SOURCE[0]}"; else _picker_here="${(%):-%x}"; fi
PICKER_ROOT="$(cd "$(dirname "$_picker_here")/.." && pwd)"
export PICKER_ROOT
unset _picker_here
if [ ! -x "$PICKER_ROOT/.venv/bin/python" ] || [ ! -f "$PICKER_ROOT/ros2_ws/install/local_setup.sh" ]; then
  echo "env.sh: not set up yet; run $PICKER_ROOT/scripts/setup.sh first" >&2
  return 1 2>/dev/null || exit 1
fi
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE
export VIRTUAL_ENV="$PICKER_ROOT/.venv"
case ":$PATH:" in *":$VIRTUAL_ENV/bin:"*) ;; *) export PATH="$VIRTUAL_ENV/bin:$PATH" ;; esac
case ":${AMENT_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;; esac
# colcon's setup files are not written for `set -u` (scripts that source this file may use it).
case $- in *u*) _picker_nounset=1; set +u ;; *) _picker_nounset= ;; esac
export COLCON_CURRENT_PREFIX="$PICKER_ROOT/ros2_ws/install"
if [ -n "${ZSH_VERSION:-}" ]; then . "$PICKER_ROOT/ros2_ws/install/local_setup.zsh"
else . "$PICKER_ROOT/ros2_ws/install/local_setup.bash"; fi
unset COLCON_CURRENT_PREFIX
[ -n "$_picker_nounset" ] && set -u
unset _picker_nounset
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
if [ "${PICKER_DDS_PROFILE:-}" != none ]; then
  export FASTRTPS_DEFAULT_PROFILES_FILE="${PICKER_DDS_PROFILE:-$PICKER_ROOT/config/fastdds.xml}"
fi
export RCUTILS_COLORIZED_OUTPUT="${RCUTILS_COLORIZED_OUTPUT:-0}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$PICKER_ROOT/log/${PICKER_RUN:-manual}/ros}"
# The pip-only install has no genuine ros2 CLI: add the project's fallback, never in front of a real one.
if ! command -v ros2 >/dev/null 2>&1 && [ -x "$PICKER_ROOT/scripts/bin/ros2" ]; then
  export PATH="$PATH:$PICKER_ROOT/scripts/bin"
fi
