#!/usr/bin/env bash
# Experiment campaigns: many seeded harvests (and benchmarks) on a Dask cluster, one table with intervals.
# Usage: scripts/campaign.sh SPEC.yaml|NAME [--scheduler tcp://HOST:8786] [--workers N] [--resume] [--json]
#          [--name N] [--seed S] [--seeds N] [--timeout S] [--only KEY...] [--collect-bags]
#        scripts/campaign.sh --scenario lab_box --controller shi_p,mehta_tsmc [--global ...] [--realism ...]
#          [--set K=V]... [--param NODE:NAME=VALUE]... --seed 7 --seeds 2 [--json]
#   NAME: a spec under config/campaigns/. Results: campaigns/NAME/ (results.jsonl, summary.md, campaign.png).
#   Default cluster: embedded, one harvest per 2 cores. docs/CAMPAIGNS.md: specs, clusters, faults.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
case "${1:-}" in -h|--help) sed -n '2,9p' "$0"; exit 0 ;; esac
PICKER_QUIET=1 "$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
exec python -m picker_eval.campaign "$@"
