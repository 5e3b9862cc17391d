#!/usr/bin/env bash
# The main job: harvest a seeded scenario end to end, record it, write the report, print a summary.
# Usage: scripts/harvest.sh [--scenario greenhouse_tomato|citrus_tree|lab_hanger|lab_box] [--seed N]
#          [--controller shi_p|mehta_exp|mehta_tsmc] [--global stereo|fixed|both] [--rtf X]
#          [--aisles N] [--aisle-length M] [--set PARAM=VALUE]... [--param NODE:NAME=VALUE]...
#          [--realism ideal|lab|field]
#          [--timeout S] [--no-record] [--run NAME]
#   Defaults: greenhouse_tomato stereo + mehta_tsmc, citrus_tree both (fixed + stereo) + mehta_tsmc,
#   lab_* stereo + shi_p.
#   --set overrides a scenario parameter, e.g. --set arrangement=2 for lab_hanger, or a realism dial,
#   e.g. --set realism.camera.read_noise_e=8 (docs/REALISM.md).
#   --realism selects the realism profile (config/realism/NAME.yaml; default: scripts/lib/scenario.sh).
#   --param sets a ROS parameter of one node, e.g. --param chassis_planner:survey_lifts=[0.5,1.15] or
#   --param arm_servo:gains=k_shoulder=0.5 (NODE: sim_bridge, stereo_ripeness, fixed_depth, gripper,
#   arm_servo, chassis_planner).
#   --rtf 1 (default) paces the simulator to real time; --rtf 0 free-runs it (all nodes follow /clock, but
#   a simulator faster than real time outruns the controllers: more sim seconds per fruit).
#   --timeout S: wall seconds for the harvest (default 1800).
# Exit code 0 only when the run completed (every planned stop visited); 2 on bad arguments.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
die() { echo "harvest.sh: $*" >&2; exit 2; }
SCENARIO=greenhouse_tomato; SEED=0; CONTROLLER=""; GLOBAL=""; RTF=1; RECORD=1; RUN=""; TIMEOUT=1800
AISLES=""; AISLE_LEN=""; SET=(); RSET=(); REALISM=""
declare -A NODE_PARAMS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) SCENARIO="${2:?}"; shift 2 ;;
    --seed) SEED="${2:?}"; shift 2 ;;
    --controller) CONTROLLER="${2:?}"; shift 2 ;;
    --global) GLOBAL="${2:?}"; shift 2 ;;
    --rtf) RTF="${2:?}"; shift 2 ;;
    --aisles) AISLES="${2:?}"; shift 2 ;;
    --aisle-length) AISLE_LEN="${2:?}"; shift 2 ;;
    --timeout) TIMEOUT="${2:?}"; shift 2 ;;
    --realism) REALISM="${2:?}"; shift 2 ;;
    --set) if [[ "${2:-}" =~ ^realism\.[a-z_]+\.[a-z_0-9]+=[^=]+$ ]]; then RSET+=("${2#realism.}")
           else [[ "${2:-}" =~ ^[a-z_]+=[^=]+$ ]] || die "--set needs KEY=VALUE (a scenario param or realism.FAMILY.DIAL), got '${2:-}'"
                SET+=("${2/=/: }"); fi; shift 2 ;;
    --param) [[ "${2:-}" =~ ^(sim_bridge|stereo_ripeness|fixed_depth|gripper|arm_servo|chassis_planner):[a-z_][a-z0-9_.]*=.+$ ]] \
               || die "--param needs NODE:NAME=VALUE with NODE a node of the graph, got '${2:-}'"
             NODE_PARAMS[${2%%:*}]+="${2#*:}"$'\n'; shift 2 ;;
    --no-record) RECORD=0; shift ;;
    --run) RUN="${2:?}"; shift 2 ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) die "unknown option '$1' (try --help)" ;;
  esac
done
# shellcheck source=lib/scenario.sh
source "$ROOT/scripts/lib/scenario.sh"
scenario_defaults "$SCENARIO" || die "unknown scenario '$SCENARIO' (greenhouse_tomato, citrus_tree, lab_hanger, lab_box)"
realism_profile || die "unknown realism profile '$REALISM' (config/realism: $(cd "$ROOT/config/realism" && ls | sed 's/.yaml//' | tr '\n' ' '))"
case "$CONTROLLER" in shi_p|mehta_exp|mehta_tsmc) ;; *) die "unknown controller '$CONTROLLER'" ;; esac
case "$GLOBAL" in stereo|fixed|both) ;; *) die "unknown global source '$GLOBAL' (stereo, fixed, both)" ;; esac
[[ "$SEED" =~ ^[0-9]+$ ]] || die "--seed must be a non-negative integer, got '$SEED'"
[[ "$RTF" =~ ^[0-9]*\.?[0-9]+$ ]] || die "--rtf must be a number >= 0, got '$RTF'"

PICKER_QUIET=1 ./scripts/setup.sh
# shellcheck source=/dev/null
source scripts/env.sh
RUN="${RUN:-harvest_${SCENARIO}_s${SEED}_$(date +%Y%m%d_%H%M%S)}"
export PICKER_RUN="$RUN"
# A private DDS domain for this run unless the user chose one: other graphs on this machine stay apart.
# The lock is held until this script and the nodes it started have exited.
if [ -z "${PICKER_KEEP_DOMAIN:-}" ]; then
  # shellcheck source=lib/domain.sh
  source scripts/lib/domain.sh
  claim_domain 20 100 || die "no private ROS_DOMAIN_ID free"
fi
LOGDIR="log/$RUN"; BAG="bags/$RUN"
mkdir -p "$LOGDIR"
cleanup() {
  ./scripts/stop_all.sh --run "$RUN" > /dev/null 2>&1 || true
}
trap cleanup EXIT
trap 'echo; echo "harvest.sh: interrupted, stopping the graph"; exit 130' INT TERM

# -p NAME:=VALUE arguments of the --param options given for node $1.
node_params() {
  local line out=()
  while IFS= read -r line; do
    [ -n "$line" ] && out+=(-p "${line%%=*}:=${line#*=}")
  done <<< "${NODE_PARAMS[$1]:-}"
  [ ${#out[@]} -eq 0 ] || printf '%s\n' "${out[@]}"
}
run_node() {  # NODE ARGS...: start_node.sh with the node's --param options appended
  local node="$1"; shift
  local extra=()
  mapfile -t extra < <(node_params "$node")
  ./scripts/start_node.sh "$node" "$@" "${extra[@]+"${extra[@]}"}" > /dev/null
}

OVR=""
[ -n "$AISLES" ] && OVR="aisles: $AISLES"
[ -n "$AISLE_LEN" ] && OVR="${OVR:+$OVR, }aisle_length: $AISLE_LEN"
for kv in "${SET[@]+"${SET[@]}"}"; do OVR="${OVR:+$OVR, }$kv"; done
[ -n "$OVR" ] && OVR="{params: {$OVR}}"
# The planner gets the greenhouse layout (rows, not fruit) of the scenario.
MAP=$(python -m picker_eval.scenario_map --scenario "$SCENARIO" --overrides "$OVR") || exit 2
if [ ${#RSET[@]} -gt 0 ]; then  # realism dials one by one: {realism: {FAMILY: {DIAL: VALUE}}} beside params
  OVR=$(python -c 'import sys, yaml
o = yaml.safe_load(sys.argv[1] or "{}") or {}
for kv in sys.argv[2:]:
    path, value = kv.split("=", 1)
    fam, name = path.split(".")
    o.setdefault("realism", {}).setdefault(fam, {})[name] = yaml.safe_load(value)
print(yaml.safe_dump(o, default_flow_style=True, width=10000).strip())' "$OVR" "${RSET[@]}") || die "bad --set realism value"
fi
read -r -a MAP_ARGS <<< "$MAP"
SIM_ARGS=(-p "scenario:=$SCENARIO" -p "seed:=$SEED" -p "rtf:=$RTF" -p "global_cameras_on_demand:=true"
          -p "realism:=$REALISM")
[ -n "$OVR" ] && SIM_ARGS+=(-p "scenario_overrides:='$OVR'")
echo "harvest.sh: run $RUN (scenario $SCENARIO, seed $SEED, controller $CONTROLLER, global $GLOBAL, realism $REALISM, rtf $RTF, domain $ROS_DOMAIN_ID)"
run_node sim_bridge "${SIM_ARGS[@]}"
if [ "$RECORD" = 1 ]; then
  ./scripts/start_node.sh recorder -p "output:=$ROOT/$BAG" -p use_sim_time:=true > /dev/null
fi
case "$GLOBAL" in
  stereo) run_node stereo_ripeness -p use_sim_time:=true "${STEREO_ARGS[@]}" ;;
  fixed) run_node fixed_depth -p use_sim_time:=true "${FIXED_ARGS[@]}" ;;
  both) run_node stereo_ripeness -p use_sim_time:=true "${STEREO_ARGS[@]}"
        run_node fixed_depth -p use_sim_time:=true "${FIXED_ARGS[@]}" ;;
esac
run_node gripper -p use_sim_time:=true
run_node arm_servo -p use_sim_time:=true -p "controller:=$CONTROLLER"
run_node chassis_planner -p use_sim_time:=true -p "global_source:=$GLOBAL" "${MAP_ARGS[@]}"

set +e
python -m picker_eval.harvest_run --run "$RUN" --logdir "$LOGDIR" --timeout "$TIMEOUT" \
  --summary "$LOGDIR/summary.json"
rc=$?
set -e
cleanup
trap - EXIT
if [ "$RECORD" = 1 ] && [ -d "$BAG" ]; then
  ./scripts/evaluate.sh "$BAG" --quiet || echo "harvest.sh: report failed (bag kept at $BAG)" >&2
  python -m picker_eval.harvest_run --print-summary "$BAG/report/metrics.json" --run "$RUN" \
    --logdir "$LOGDIR" || true
  echo "harvest.sh: bag $BAG, report $BAG/report/report.html"
fi
echo "harvest.sh: logs in $LOGDIR"
exit "$rc"
