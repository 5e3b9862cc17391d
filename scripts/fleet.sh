#!/usr/bin/env bash
# A fleet in one greenhouse: N robots harvest one seeded greenhouse of A aisles, handed out by a
# fleet_coordinator; per-robot bags and the fleet report (docs/FLEET.md).
# Usage: scripts/fleet.sh [--robots N] [--aisles A] [--aisle-length M] [--seed S] [--rtf X]
#          [--hosts local|netns] [--kill ROBOT:PICKS] [--liveness S] [--realism NAME] [--timeout S]
#          [--run NAME] [--json]
#   --robots N (2), --aisles A (4), --aisle-length M (the scenario's, 6 m), --seed S (0) of greenhouse_tomato.
#   --rtf X (0.25): every robot's simulator paced to X times real time (2 cores hold two paced graphs at 0.25,
#     three at 0.15: docs/FLEET.md); 0 free-runs (not for a fleet: the robots' clocks would drift apart).
#   --hosts local (default): every process on this host, LOCALHOST discovery. netns: each robot and the
#     coordinator its own network namespace on one bridge, DDS across it only (scripts/lib/netns.sh; root).
#   --kill ROBOT:PICKS: kill ROBOT's whole graph (SIGKILL, e.g. robot1:6) once it has picked PICKS fruit.
#   --liveness S: the coordinator declares a robot dead after S wall seconds of silence (default 20).
#   --timeout S: wall seconds for the harvest (default 5400). --json: one line of figures on stdout.
# Exit code 0 only when every aisle was harvested; 1 otherwise; 2 on bad arguments.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
die() { echo "fleet.sh: $*" >&2; exit 2; }
ROBOTS=2; AISLES=4; AISLE_LEN=""; SEED=0; RTF=0.25; HOSTS=local; KILL=""; LIVENESS=20; REALISM=""
TIMEOUT=5400; RUN=""; JSON=0
while [ $# -gt 0 ]; do
  case "$1" in
    --robots) ROBOTS="${2:?}"; shift 2 ;;
    --aisles) AISLES="${2:?}"; shift 2 ;;
    --aisle-length) AISLE_LEN="${2:?}"; shift 2 ;;
    --seed) SEED="${2:?}"; shift 2 ;;
    --rtf) RTF="${2:?}"; shift 2 ;;
    --hosts) HOSTS="${2:?}"; shift 2 ;;
    --kill) KILL="${2:?}"; shift 2 ;;
    --liveness) LIVENESS="${2:?}"; shift 2 ;;
    --realism) REALISM="${2:?}"; shift 2 ;;
    --timeout) TIMEOUT="${2:?}"; shift 2 ;;
    --run) RUN="${2:?}"; shift 2 ;;
    --json) JSON=1; shift ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) die "unknown option '$1' (try --help)" ;;
  esac
done
[[ "$ROBOTS" =~ ^[1-8]$ ]] || die "--robots must be 1..8, got '$ROBOTS'"
[[ "$AISLES" =~ ^[1-8]$ ]] || die "--aisles must be 1..8 (the greenhouse scenario's range), got '$AISLES'"
[ -z "$AISLE_LEN" ] || [[ "$AISLE_LEN" =~ ^[0-9]*\.?[0-9]+$ ]] || die "--aisle-length must be a number, got '$AISLE_LEN'"
[[ "$SEED" =~ ^[0-9]+$ ]] || die "--seed must be a non-negative integer, got '$SEED'"
[[ "$RTF" =~ ^[0-9]*\.?[0-9]+$ ]] || die "--rtf must be a number >= 0, got '$RTF'"
[[ "$LIVENESS" =~ ^[0-9]*\.?[0-9]+$ ]] || die "--liveness must be a number of seconds, got '$LIVENESS'"
[[ "$TIMEOUT" =~ ^[0-9]+$ ]] || die "--timeout must be whole seconds, got '$TIMEOUT'"
case "$HOSTS" in local|netns) ;; *) die "--hosts must be local or netns, got '$HOSTS'" ;; esac
if [ -n "$KILL" ]; then
  [[ "$KILL" =~ ^robot([1-8]):([0-9]+)$ ]] || die "--kill needs robotK:PICKS, got '$KILL'"
  [ "${BASH_REMATCH[1]}" -le "$ROBOTS" ] || die "--kill names robot${BASH_REMATCH[1]}, but there are $ROBOTS"
fi
if [ "$HOSTS" = netns ] && [ "$(id -u)" != 0 ]; then die "--hosts netns needs root (network namespaces)"; fi

SCENARIO=greenhouse_tomato; CONTROLLER=""; GLOBAL=""
# shellcheck source=lib/scenario.sh
source "$ROOT/scripts/lib/scenario.sh"
scenario_defaults "$SCENARIO"
realism_profile || die "unknown realism profile '$REALISM'"
PICKER_QUIET=1 ./scripts/setup.sh
# shellcheck source=/dev/null
source scripts/env.sh
RUN="${RUN:-fleet_r${ROBOTS}_a${AISLES}_s${SEED}_$(date +%Y%m%d_%H%M%S)}"
[[ "$RUN" =~ ^[A-Za-z0-9_.-]+$ ]] || die "--run: letters, digits, _ . - only"
LOGDIR="log/$RUN"; BAGDIR="bags/$RUN"
mkdir -p "$LOGDIR" "$BAGDIR"
# One DDS domain for the whole fleet (as one ROS_DOMAIN_ID on a site network), private on this machine.
# shellcheck source=lib/domain.sh
source scripts/lib/domain.sh
claim_domain 20 100 || die "no private ROS_DOMAIN_ID free"

OVR="aisles: $AISLES"
[ -n "$AISLE_LEN" ] && OVR="$OVR, aisle_length: $AISLE_LEN"
MAP=$(python -m picker_eval.scenario_map --scenario "$SCENARIO" --overrides "{params: {$OVR}}") || exit 2
read -r -a MAP_ARGS <<< "$MAP"
CENTRES=$(sed -E 's/.*aisle_centres_y:=\[([^]]*)\].*/\1/' <<< "$MAP")
XRANGE=$(sed -E 's/.*aisle_x_range:=\[([^]]*)\].*/\1/' <<< "$MAP")
IFS=, read -r -a CY <<< "$CENTRES"
ROBOT_NAMES=(); for k in $(seq 1 "$ROBOTS"); do ROBOT_NAMES+=("robot$k"); done
HOST_NAMES=(coord "${ROBOT_NAMES[@]}")

# ---- hosts -------------------------------------------------------------------------------------------
declare -A HOST_ENV=()
if [ "$HOSTS" = netns ]; then
  # shellcheck source=lib/netns.sh
  source scripts/lib/netns.sh
fi
cleanup() {
  local h
  for h in "${ROBOT_NAMES[@]}" coord; do ./scripts/stop_all.sh --run "$RUN/$h" > /dev/null 2>&1 || true; done
  if [ "$HOSTS" = netns ]; then netns_down; fi
}
trap cleanup EXIT
trap 'echo; echo "fleet.sh: interrupted, stopping the fleet" >&2; exit 130' INT TERM
if [ "$HOSTS" = netns ]; then
  netns_up "$(printf '%x' $(( $$ % 65536 )))" "${HOST_NAMES[@]}" || { echo "fleet.sh: network namespaces failed" >&2; exit 1; }
  mkdir -p "$LOGDIR/dds"
  for h in "${HOST_NAMES[@]}"; do
    netns_dds_profile "$h" "$ROOT/$LOGDIR/dds/$h.xml"
    # FASTRTPS_DEFAULT_PROFILES_FILE too: fleet_run starts without env.sh, which maps PICKER_DDS_PROFILE.
    HOST_ENV[$h]="PICKER_DDS_PROFILE=$ROOT/$LOGDIR/dds/$h.xml FASTRTPS_DEFAULT_PROFILES_FILE=$ROOT/$LOGDIR/dds/$h.xml"
    HOST_ENV[$h]+=" ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET"
  done
fi
on_host() {  # HOST CMD...: run CMD on HOST (its namespaces and DDS profile under --hosts netns)
  local h=$1; shift
  if [ "$HOSTS" = netns ]; then
    # shellcheck disable=SC2086
    netns_exec "$h" env ${HOST_ENV[$h]} "$@"
  else
    "$@"
  fi
}
start() {  # HOST NODE ARGS...
  local h=$1 node=$2; shift 2
  on_host "$h" ./scripts/start_node.sh --run "$RUN/$h" "$node" "$@" > /dev/null
}

echo "fleet.sh: run $RUN: $ROBOTS robot(s), $AISLES aisle(s) [$CENTRES] x [$XRANGE], seed $SEED, rtf $RTF," \
     "hosts $HOSTS, domain $ROS_DOMAIN_ID" >&2
# ---- the coordinator's host: the fleet bag, the coordinator ------------------------------------------
start coord recorder -p "output:=$ROOT/$BAGDIR/fleet" -p "exclude:=^/(?!fleet/|world/)"
start coord fleet_coordinator "${MAP_ARGS[@]}" -p "liveness_timeout_s:=$LIVENESS"
# ---- the robots: each a namespaced graph with its own simulator of the one seeded greenhouse ---------
for k in $(seq 1 "$ROBOTS"); do
  r="robot$k"
  # Robots wait at the -x headland, each at the head of an aisle (beyond the last one when there are more).
  i=$((k - 1)); if [ "$i" -lt "${#CY[@]}" ]; then y=${CY[$i]}; else
    y=$(python -c "import sys; c=[float(v) for v in sys.argv[1].split(',')]; print(c[-1] + (c[-1] - c[0] if len(c) > 1 else 0.8) / max(len(c) - 1, 1) * ($k - len(c)))" "$CENTRES"); fi
  NS=(-r "__ns:=/$r" -r "/tf:=/$r/tf" -r "/tf_static:=/$r/tf_static" -r "/clock:=/$r/clock")
  SIMOVR="{params: {$OVR}, robot: {x: -0.6, y: $y, yaw: 0.0}}"
  start "$r" sim_bridge "${NS[@]}" -p "scenario:=$SCENARIO" -p "seed:=$SEED" -p "rtf:=$RTF" \
    -p "global_cameras_on_demand:=true" -p "realism:=$REALISM" -p "scenario_overrides:='$SIMOVR'" \
    -p "frame_prefix:=$r/" -p "world_sync_topic:=/world/fruit_taken" -p "world_sync_name:=$r"
  start "$r" recorder "${NS[@]}" -p "output:=$ROOT/$BAGDIR/$r" -p use_sim_time:=true -p "exclude:=^/(?!$r/|world/)"
  case "$GLOBAL" in
    stereo|both) start "$r" stereo_ripeness "${NS[@]}" -p use_sim_time:=true -p "base_frame:=$r/base_link" \
                   "${STEREO_ARGS[@]}" ;;
  esac
  case "$GLOBAL" in
    fixed|both) start "$r" fixed_depth "${NS[@]}" -p use_sim_time:=true -p "base_frame:=$r/base_link" \
                  "${FIXED_ARGS[@]}" ;;
  esac
  start "$r" gripper "${NS[@]}" -p use_sim_time:=true
  start "$r" arm_servo "${NS[@]}" -p use_sim_time:=true -p "controller:=$CONTROLLER" -p "base_frame:=$r/base_link"
  start "$r" chassis_planner "${NS[@]}" -p use_sim_time:=true -p "global_source:=$GLOBAL" \
    -p "base_frame:=$r/base_link" -p fleet_ns:=/fleet -p "robot_name:=$r"
done

# ---- the harvest -------------------------------------------------------------------------------------
KILL_ARGS=(); [ -n "$KILL" ] && KILL_ARGS=(--kill "$KILL")
set +e
on_host coord python -m picker_fleet.fleet_run --run "$RUN" --robots "$(IFS=,; echo "${ROBOT_NAMES[*]}")" \
  --logdir "$LOGDIR" --timeout "$TIMEOUT" "${KILL_ARGS[@]+"${KILL_ARGS[@]}"}" \
  --summary "$LOGDIR/fleet_summary.json" --meta "{\"rtf\": $RTF, \"hosts\": \"$HOSTS\", \"seed\": $SEED, \
\"aisle_centres_y\": [$CENTRES], \"aisle_x_range\": [$XRANGE], \"realism\": \"$REALISM\"}" >&2
rc=$?
set -e
cleanup
trap - EXIT
# ---- per-robot bags and the fleet report -------------------------------------------------------------
for r in "${ROBOT_NAMES[@]}"; do
  if [ -d "$BAGDIR/$r" ] && [ ! -f "$BAGDIR/$r/metadata.yaml" ]; then  # the recorder did not close it
    echo "fleet.sh: $r's bag was cut off (its graph was killed): recovering it" >&2
    ./scripts/bag_recover.sh "$BAGDIR/$r" >&2 || echo "fleet.sh: recovery of $BAGDIR/$r failed" >&2
  fi
done
REPORT_ARGS=(--run-dir "$BAGDIR" --summary "$LOGDIR/fleet_summary.json")
[ "$JSON" = 1 ] && REPORT_ARGS+=(--json)
python -m picker_eval.fleet_report "${REPORT_ARGS[@]}" || { echo "fleet.sh: fleet report failed" >&2; rc=1; }
echo "fleet.sh: bags in $BAGDIR, report $BAGDIR/fleet_report.json, logs in $LOGDIR" >&2
exit "$rc"
