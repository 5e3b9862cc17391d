# `scripts/bench.sh all` as a campaign: every benchmark and every benchmark harvest, one job each, as
# scripts/bench.sh all runs them; on a cluster:
#   scripts/campaign.sh config/campaigns/bench_all.yaml --scheduler tcp://HOST:8786
# Not usable yet: `report: bench_all` (writing docs/RESULTS.md's bench-all table and results/KEY/MODULE.json
# from the campaign's records) has no writer, and the campaign refuses the spec before any job starts.
# scripts/bench.sh all still runs its benchmarks itself, one after another.
# Options of bench.sh all map onto it: --seed (first seed), --harvest-seeds (seeds per harvest cell),
# --only KEY... (the benchmarks/figure groups below).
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
