# The ideal world: every dial off (perfect cameras and calibration, exact joints and odometry, box
# leaves, lone fruit, rigid grasp). The simulator before realism profiles, bit for bit.
# Dials and units: picker_world.realism; values and sources of every profile: docs/REALISM.md.
{}
