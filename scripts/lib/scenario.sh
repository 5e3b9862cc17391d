# Per-scenario defaults, shared by harvest.sh and start_all.sh (sourced, not run).
# realism_profile: sets REALISM where it is empty (REALISM_DEFAULT) and checks that its file exists.
# scenario_defaults SCENARIO: sets CONTROLLER and GLOBAL where they are empty, and FIXED_ARGS / STEREO_ARGS
# (the perception nodes' scenario parameter files; needs ROOT); returns 1 for an unknown scenario.
# Greenhouse: the finite-time servo (mehta_tsmc: shorter approaches and cycles than shi_p in the harvest
# benchmark). Shi's rigs keep Shi's law.
# Citrus: Mehta's fixed camera fused with the lift's stereo pair (the fixed camera's one view misses fruit
# behind leaves; `--global fixed` for Mehta's camera alone), with the citrus colour bands and size priors.
# The figures behind these choices: docs/RESULTS.md (scripts/bench.sh all).
# Realism profile (config/realism/NAME.yaml, docs/REALISM.md) where REALISM is empty: the scripts' default.
REALISM_DEFAULT=ideal
realism_profile() {  # sets REALISM where empty; returns 1 for an unknown profile
  : "${REALISM:=$REALISM_DEFAULT}"
  [ -f "$ROOT/config/realism/$REALISM.yaml" ]
}
scenario_defaults() {
  case "$1" in
    greenhouse_tomato) : "${CONTROLLER:=mehta_tsmc}" "${GLOBAL:=stereo}" ;;
    lab_hanger|lab_box) : "${CONTROLLER:=shi_p}" "${GLOBAL:=stereo}" ;;
    citrus_tree) : "${CONTROLLER:=mehta_tsmc}" "${GLOBAL:=both}" ;;
    *) return 1 ;;
  esac
  FIXED_ARGS=(); STEREO_ARGS=()
  if [ "$1" = citrus_tree ]; then
    FIXED_ARGS=(--params-file "$ROOT/config/fixed_depth_citrus.yaml")
    STEREO_ARGS=(--params-file "$ROOT/config/stereo_ripeness_citrus.yaml")
  fi
}
