# Parameters of the `gripper` node (picker_control/gripper_node.py), ros2 params-file format.
# Closures are fractions of robot.yaml gripper.finger_travel (0 open .. 1 fully closed). With the 0.10 m
# open gap and 0.045 m travel per finger, a fruit of diameter d stops the fingers at closure
# (0.10 - d) / 0.09: 6-8 cm tomatoes at 0.22-0.44, citrus (75-77 mm) at 0.26-0.28.
/**:
  ros__parameters:
    debounce_count: 3            # consecutive blocked photoelectric readings before closing
    open_closure_max: 0.05       # fingers count as open at or below this closure
    contact_closure_min: 0.08    # a stall below this = the fingers did not move (fruit > 9.3 cm?)
    fruit_closure_max: 0.85      # closing past this = nothing (or only a leaf) between the fingers
    stall_tolerance: 0.01        # closure change that still counts as "stopped"
    stall_time_s: 0.15           # fingers stopped this long = resting on the fruit
    close_timeout_s: 1.5         # CLOSING -> FAULT when neither stall nor overshoot by then
    release_timeout_s: 1.5       # RELEASING -> FAULT when the fingers have not opened by then
    finger_timeout_s: 0.5        # finger readings older than this while closing/releasing -> FAULT
    finger_travel_m: .nan        # NaN: read robot.yaml gripper.finger_travel
    beam_trigger_distance_m: .nan  # NaN: read robot.yaml gripper.beam_trigger_distance
    robot_config_dir: ""         # empty: $PICKER_ROOT/config
    state_rate_hz: 2.0           # periodic gripper/state and gripper/command
    tick_rate_hz: 50.0           # timeout evaluation
    warn_throttle_s: 2.0
