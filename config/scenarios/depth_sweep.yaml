# One fruit at a commanded distance / lateral offset from a camera, optionally partly hidden by a leaf
# (ranging and depth experiments: Shi 20-130 cm, Mehta 100 mm steps). Benches move it with
# World.place_fruit_in_view().
kind: depth_sweep
description: single fruit in front of a camera
params:
  camera: stereo_left
  distance: 0.5
  lateral: [0.0, 0.0]
  occlusion: 0.0
  diameter: 0.07
  stage: 2
  citrus: false
robot: {x: 0.0, y: 0.0, yaw: 0.0, lift: 0.5}
lighting: {randomize: false}
