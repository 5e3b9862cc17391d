# Shi 2020 Table 5: five tomatoes on a hanger beside the robot, one green; arrangement 0-3 fixed, 4 varied.
# Parameters: picker_world.scenarios.lab.HangerParams.
kind: lab_hanger
description: continuous-picking rig (5 tomatoes, one green)
params:
  arrangement: 0              # 0 row, 1 zig-zag, 2 diagonal, 3 V, 4 seeded
  side: right                 # right | left of the robot
  distance: 0.40              # m from the arm base across the aisle
  diameter: 0.07              # m
robot: {x: 0.0, y: 0.0, yaw: 0.0, lift: 0.5}   # start: m, m, rad, lift m
lighting: {randomize: false}
