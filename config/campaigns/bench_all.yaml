# `scripts/bench.sh all` as a campaign: every benchmark and every benchmark harvest seed, one job each, then
# the bench-all table of docs/RESULTS.md (between its markers) and results/KEY/harvest.json, as bench.sh all
# writes them (picker_eval.campaign.bench_report). On a cluster:
#   scripts/campaign.sh bench_all --scheduler tcp://HOST:8786
# Options of bench.sh all map onto campaign.sh: --seed (first seed), --seeds (its --harvest-seeds: seeds per
# harvest cell), --only KEY... (the benchmarks and cells below).
name: bench_all
description: every benchmark of scripts/bench.sh all
report: bench_all
seed: 0
seeds: 3            # greenhouse and citrus seeds SEED .. SEED+2, pooled
timeout: 1800
retries: 1
benchmarks:
  - {key: sim, module: sim}
  - {key: stereo, module: stereo}
  - {key: depth, module: depth}
  - {key: servo, module: servo}
  - {key: grasp, module: grasp}
  - {key: record, module: record}
cells:
  - {key: harvest, scenario: greenhouse_tomato}
  - {key: citrus, scenario: citrus_tree, controller: mehta_tsmc, global: both}
  - {key: citrus_fixed, scenario: citrus_tree, controller: mehta_tsmc, global: fixed}
  # Shi's Table 5 hanger: arrangement k on seed SEED+k, one run each.
  - {key: lab_hanger_0, bench: lab_hanger, scenario: lab_hanger, set: [arrangement=0], seeds: 1, seed_offset: 0}
  - {key: lab_hanger_1, bench: lab_hanger, scenario: lab_hanger, set: [arrangement=1], seeds: 1, seed_offset: 1}
  - {key: lab_hanger_2, bench: lab_hanger, scenario: lab_hanger, set: [arrangement=2], seeds: 1, seed_offset: 2}
  - {key: lab_hanger_3, bench: lab_hanger, scenario: lab_hanger, set: [arrangement=3], seeds: 1, seed_offset: 3}
  - {key: lab_hanger_4, bench: lab_hanger, scenario: lab_hanger, set: [arrangement=4], seeds: 1, seed_offset: 4}
