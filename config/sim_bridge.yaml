# sim_bridge parameters (ros2 params-file). Rates are in sim time unless noted; cameras render only while
# someone subscribes to their image_raw.
/**:
  ros__parameters:
    scenario: greenhouse_tomato
    seed: 0
    scenario_overrides: ""      # YAML mapping merged into the scenario, e.g. "{params: {aisles: 2}}"
    config_dir: ""              # "" = the repository's config/
    renderer: auto              # auto (EGL if it loads, else TinyRenderer) | egl | tiny
    physics_rate_hz: 240.0
    rtf: 1.0                    # real-time factor; 0 = free-run
    clock_rate_hz: 100.0
    joint_state_rate_hz: 100.0
    tf_rate_hz: 50.0            # /tf and odom
    photoelectric_rate_hz: 100.0
    fruits_rate_hz: 2.0         # sim/fruits (truth, evaluation only)
    diagnostics_rate_hz: 1.0    # wall clock
    stereo_rate_hz: 1.0         # the pair, 1280x720 each
    fixed_camera_rate_hz: 2.0   # 640x480
    hand_camera_rate_hz: 30.0   # 320x240; arm_servo drops features older than 0.1 s, so >= 30 Hz while servoing
    cmd_vel_timeout_s: 0.5      # chassis watchdog
    arm_command_timeout_s: 0.2  # arm velocity watchdog
    publish_map_odom: true
    start_paused: false
