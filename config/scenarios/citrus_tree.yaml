# Mehta & Burks style artificial citrus canopy: a row of trees on the robot's right, 75 x 77 mm oranges.
# Parameters: picker_world.scenarios.citrus.CitrusParams. Lengths in m, map frame.
kind: citrus_tree
description: a canopy row of three trees with orange (ripe) and green (unripe) citrus
params:
  trees: 3
  tree_spacing: 1.4           # m between trunks along x
  row_y: -0.75                # m, canopy row centre line (map y); negative = the robot's right
  fruit_per_tree: 14
  ripe_fraction: 0.7          # share of ripe (orange) fruit
robot: {x: 0.0, y: 0.0, yaw: 0.0, lift: 0.6}   # start: m, m, rad, lift m
lighting: {randomize: true}
