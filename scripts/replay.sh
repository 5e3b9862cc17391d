#!/usr/bin/env bash
# Replay a bag with the recorded timing and QoS, publishing /clock (nodes with use_sim_time follow it).
# Usage: scripts/replay.sh BAG [--rate R] [--loop] [--topics T ...] [--start S] [--delay D] [--step]
#                              [--no-clock] [--clock-rate HZ] [--wait-for TOPIC ...] [--wait-timeout S]
#   --wait-for: hold playback until each TOPIC has a matched subscriber (at most --wait-timeout, 30 s).
#   --start S: skip S seconds (latched topics such as /tf_static recorded before S are still sent first).
#   --step: start paused; Enter publishes the next message, `c` + Enter continues, `p` + Enter pauses
#   (or call the services /player/step and /player/pause).
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
case "${1:-}" in ""|-h|--help) sed -n '2,8p' "$0"; exit 0 ;; esac
[ -f "$ROOT/ros2_ws/install/.picker_build" ] || PICKER_QUIET=1 "$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
exec python -m picker_bag.player_node "$@"
