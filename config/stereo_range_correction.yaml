# Shi eq. 11 range-correction model for stereo_ripeness: error_m = a * z_m ** b
# (z = measured depth along the left optical axis, m), subtracted from z. Written by
# `python -m picker_eval.calibrate_stereo_range --seed 12345` from the depth_sweep scenario.
model:
  a: 0.0
  b: 1.0
fit:
  seed: 12345
  samples: 59.0
  rms_before_mm: 1.08342
  rms_after_mm: 0.970258
  rms_cv_before_mm: 1.08342
  rms_cv_after_mm: 1.04374
  mean_before_mm: -0.381497
  mean_after_mm: -0.082941
  candidate_a: -0.000462185
  candidate_b: 4.0
  kept: 0.0
