# Shi eq. 11 range-correction model for stereo_ripeness: error_m = a * z_m ** b (z = measured depth
# along the left optical axis, m), subtracted from z. Written by
# `python -m picker_tools.calibrate_stereo_range --seed 12345` on 2026-12-14 from the depth_sweep scenario.
model:
  a: -0.0004621854757357816
  b: 4.0
fit:
  seed: 12345
  samples: 59.0
  rms_before_mm: 1.0834
  rms_after_mm: 0.9703
  mean_before_mm: -0.3815
  mean_after_mm: -0.0829
