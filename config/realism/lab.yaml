# A well-run research greenhouse: a calibrated rig, servos in good order, a tidy crop on pipe rails.
# Dials and units: picker_world.realism; the source of every value: docs/REALISM.md.
camera:
  full_well_e: 10000          # e- at full scale
  read_noise_e: 5.0           # e- rms
  exposure_drift: 0.02        # 1/sqrt(s), log gain
  white_balance_drift: 0.01   # 1/sqrt(s), log R/G and B/G
  white_balance_max: 0.03
  exposure_time_s: 0.004
  distortion: [-0.08, 0.02, 0.0, 0.0, 0.0]   # plumb_bob k1 k2 p1 p2 k3, in camera_info
  shadows: true
calibration:                  # residuals of a calibrated rig (1 sd)
  focal_sd_rel: 0.002
  principal_sd_px: 1.0
  baseline_sd_m: 0.0002
  stereo_rotation_sd_rad: 0.0005
  mount_translation_sd_m: 0.002
  mount_rotation_sd_rad: 0.002
  hand_eye_translation_sd_m: 0.002
  hand_eye_rotation_sd_rad: 0.005
actuators:
  tracking_time_constant_s: 0.03
  backlash_rad: 0.002
  speed_fraction: 0.95
  accel_time_s: 0.2
  encoder_noise_rad: 0.0005
  encoder_resolution_rad: 0.0015   # 4096 counts per turn
  wheel_slip_sd: 0.01
  wheel_slip_noise: 0.005
  yaw_drift_sd: 0.002
scene:
  leaf_shape: true
  leaf_colour_sd: 0.1
  fruit_colour_sd: 0.1
  fruit_size_sd_rel: 0.05
  fruit_shape_sd_rel: 0.03
  greenhouse: true
  background_rows: 2
plants:
  trusses: true
  truss_size: [3, 7]
  leaf_density: 1.5
  occluding_fraction: 0.3
  stem_occluders: 0.1
  detach_force_n: [15.0, 4.0]
  grip_force_n: 30.0
  pedicel_length_m: 0.02
  swing_damping: 0.05
