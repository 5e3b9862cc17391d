# The servo-law comparison of greenhouse_controllers.yaml on a short aisle: 0.8 m of planted row instead of
# 6 m (about 3 ripe fruit per seed instead of about 20), so the 30 whole-graph harvests fit in well under an
# hour on one 2-core machine. Same laws, same seeds (20-34), paired by seed; the figures are of this short
# aisle, not of the full greenhouse.
name: greenhouse_controllers_aisle0.8m
description: shi_p against mehta_tsmc on greenhouse_tomato with a 0.8 m aisle, 15 seeds each
base: {scenario: greenhouse_tomato, aisle_length: 0.8}
matrix:
  controller: [shi_p, mehta_tsmc]
seed: 20
seeds: 15
timeout: 600
retries: 1
