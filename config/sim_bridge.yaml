# sim_bridge parameters (ros2 params-file); the definitions, with ranges, are
# picker_world.bridge_params.SimBridgeParams (`ros2 param describe /sim_bridge NAME`). Rates are Hz of sim
# time unless noted; cameras render only while someone subscribes to their image_raw.
/**:
  ros__parameters:
    scenario: greenhouse_tomato # config/scenarios/NAME.yaml
    seed: 0                     # the scenario's random seed: same seed, same world
    scenario_overrides: ""      # YAML mapping merged into the scenario, e.g. "{params: {aisles: 2}}"
    config_dir: ""              # "" = the installed config (picker_core.resources.config_dir())
    renderer: auto              # auto (EGL if it loads, else TinyRenderer) | egl | tiny
    physics_rate_hz: 240.0      # fixed physics step = 1 / this
    rtf: 1.0                    # real-time factor (sim s per wall s) to pace to; 0 = free-run
    clock_rate_hz: 100.0        # /clock
    joint_state_rate_hz: 100.0
    tf_rate_hz: 50.0            # /tf and odom
    photoelectric_rate_hz: 100.0
    fruits_rate_hz: 2.0         # sim/fruits (truth, evaluation only)
    diagnostics_rate_hz: 1.0    # wall clock
    stereo_rate_hz: 1.0         # the pair, 1280x720 each
    fixed_camera_rate_hz: 2.0   # 640x480
    hand_camera_rate_hz: 30.0   # 320x240; arm_servo drops features older than 0.1 s, so >= 30 Hz while servoing
    cmd_vel_timeout_s: 0.5      # s of sim time without cmd_vel before the chassis stops
    arm_command_timeout_s: 0.2  # s of sim time without arm velocity commands before the arm holds
    publish_map_odom: true      # map -> odom (identity: odometry is exact in the simulation) on /tf
    start_paused: false
