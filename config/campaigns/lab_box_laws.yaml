# Shi's pick-box rig harvested with two servo laws on the same two seeds: the short campaign the
# cluster tests and the two-cluster comparison use (4 harvests of ~1 min of simulated time each).
name: lab_box_laws
description: shi_p against mehta_tsmc on the pick-box rig (lab_box)
base: {scenario: lab_box}
matrix:
  controller: [shi_p, mehta_tsmc]
seed: 7
seeds: 2
timeout: 600
retries: 1
