# One fruit at a commanded distance / lateral offset from a camera, optionally partly hidden by a leaf
# (ranging and depth experiments: Shi 20-130 cm, Mehta 100 mm steps). Benches move it with
# World.place_fruit_in_view(). Parameters: picker_world.scenarios.lab.DepthSweepParams.
kind: depth_sweep
description: single fruit in front of a camera
params:
  camera: stereo_left         # stereo_left | stereo_right | fixed_camera | hand_camera
  distance: 0.5               # m along the optical axis
  lateral: [0.0, 0.0]         # m along optical x, y at that distance
  occlusion: 0.0              # fraction of the fruit's image disk hidden by a leaf, 0..0.9
  diameter: 0.07              # m (tomato; citrus: true uses 75 x 77 mm axes)
  stage: 2                    # 0 unripe, 1 turning, 2 ripe
  citrus: false
robot: {x: 0.0, y: 0.0, yaw: 0.0, lift: 0.5}   # start: m, m, rad, lift m
lighting: {randomize: false}
