# The servo-law comparison on the greenhouse aisle: 2 laws x 15 seeds = 30 whole-graph harvests (~3 min of
# wall time each on a 2-core machine; split over the workers of the cluster). Seeds 20-34 are not among
# the seeds the benchmarks and the tuning use (0-4). Paired by seed: the same seed is the same aisle.
name: greenhouse_controllers
description: shi_p against mehta_tsmc on greenhouse_tomato, 15 seeds each
base: {scenario: greenhouse_tomato}
matrix:
  controller: [shi_p, mehta_tsmc]
seed: 20
seeds: 15
timeout: 1800
retries: 1
