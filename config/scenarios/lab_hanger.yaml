# Shi 2020 Table 5: five tomatoes on a hanger beside the robot, one green; arrangement 0-3 fixed, 4 varied.
kind: lab_hanger
description: continuous-picking rig (5 tomatoes, one green)
params:
  arrangement: 0
  side: right
  distance: 0.40
  diameter: 0.07
robot: {x: 0.0, y: 0.0, yaw: 0.0, lift: 0.5}
lighting: {randomize: false}
