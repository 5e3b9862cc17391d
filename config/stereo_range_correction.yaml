# Shi eq. 11 range-correction model for stereo_ripeness: error_m = a * z_m ** b (z = measured depth along
# the left optical axis, m), subtracted from z. Placeholder (no correction) until
# `python -m picker_tools.calibrate_stereo_range` rewrites this file from the depth_sweep scenario.
model:
  a: 0.0
  b: 1.0
