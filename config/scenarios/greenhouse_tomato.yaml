# Greenhouse tomato rows (Shi 2020, Figs. 4-5): aisles along x, plant rows at +-0.40 m from each aisle centre,
# 15 cm thick canopy, fruit at 0.30-1.60 m, 6-8 cm, ripe / turning / unripe; some leaves in front of fruit.
# Parameters: picker_world.scenarios.greenhouse.GreenhouseParams. Lengths in m, map frame.
kind: greenhouse_tomato
description: greenhouse tomato aisle(s) with two plant rows each
params:
  aisles: 1
  aisle_length: 6.0           # m of planted row along x (from x = 0)
  inter_ridge: 0.80           # m between plant-row centre lines
  plant_thickness: 0.15       # m of canopy across the row
  plant_spacing: 0.40         # m between plants along a row
  fruit_density: 4.0          # fruit per metre of row
  fruit_height: [0.30, 1.60]  # m above the ground
  fruit_diameter: [0.06, 0.08]   # m
  stage_probabilities: [0.35, 0.20, 0.45]   # unripe, turning, ripe
  leaves_per_plant: 8
  occluding_leaf_fraction: 0.25   # share of fruit with a leaf partly in front of them
robot: {x: -0.6, y: 0.0, yaw: 0.0, lift: 0.4}   # start: m, m, rad, lift m
lighting: {randomize: true}
