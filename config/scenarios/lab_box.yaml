# Shi 2020 Table 4: fruit at the 8 vertices of the pick box (eq. 7) relative to the arm base.
# vertex -1 = all eight; 0..7 = one (index = 4*iz + 2*iy + ix over box_x, box_y, box_z).
# Parameters: picker_world.scenarios.lab.BoxParams.
kind: lab_box
description: pick-box vertex rig
params:
  vertex: -1
  side: right                 # right | left of the robot
  diameter: 0.07              # m
robot: {x: 0.0, y: 0.0, yaw: 0.0, lift: 0.5}   # start: m, m, rad, lift m
lighting: {randomize: false}
