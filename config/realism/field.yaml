# A commercial crop: a rig calibrated once and knocked about since, worn servos, a dense crop, daylight
# that comes and goes. Dials and units: picker_world.realism; the source of every value: docs/REALISM.md.
camera:
  full_well_e: 10000
  read_noise_e: 8.0
  exposure_drift: 0.05
  auto_exposure_target: 0.45
  ae_time_constant_s: 0.5
  ae_max_gain: 4.0
  white_balance_drift: 0.03
  white_balance_max: 0.08
  exposure_time_s: 0.008
  distortion: [-0.15, 0.05, 0.0005, -0.0005, 0.0]
  shadows: true
calibration:
  focal_sd_rel: 0.005
  principal_sd_px: 3.0
  baseline_sd_m: 0.0005
  stereo_rotation_sd_rad: 0.001
  mount_translation_sd_m: 0.005
  mount_rotation_sd_rad: 0.005
  hand_eye_translation_sd_m: 0.004
  hand_eye_rotation_sd_rad: 0.01
actuators:
  tracking_time_constant_s: 0.06
  backlash_rad: 0.005
  speed_fraction: 0.85
  accel_time_s: 0.3
  encoder_noise_rad: 0.001
  encoder_resolution_rad: 0.0015
  wheel_slip_sd: 0.03
  wheel_slip_noise: 0.01
  yaw_drift_sd: 0.005
scene:
  leaf_shape: true
  leaf_colour_sd: 0.2
  fruit_colour_sd: 0.2
  fruit_size_sd_rel: 0.1
  fruit_shape_sd_rel: 0.06
  greenhouse: true
  background_rows: 3
plants:
  trusses: true
  truss_size: [3, 7]
  leaf_density: 2.5
  occluding_fraction: 0.45
  stem_occluders: 0.25
  detach_force_n: [20.0, 6.0]
  grip_force_n: 30.0
  pedicel_length_m: 0.03
  swing_damping: 0.02
