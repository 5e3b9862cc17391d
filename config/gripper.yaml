# Overrides of the `gripper` node's parameters (ros2 params-file format), loaded by scripts/start_node.sh.
# Each parameter is defined once, with its default, unit, range and description, on its dataclass:
#   picker_core.gripper_fsm.GripperFsmConfig  grasp thresholds (closures are fractions of
#                                             robot.yaml gripper.finger_travel: 0 open .. 1 fully closed)
#   picker_core.gripper_fsm.GripperGeometry   finger_travel_m, beam_trigger_distance_m (m; NaN = robot.yaml)
#   picker_control.gripper_node.GripperParams robot_config_dir, state_rate_hz, tick_rate_hz, warn_throttle_s
# (`ros2 param describe /gripper NAME` shows the same). This robot runs on the defaults: with the 0.10 m open
# gap and 0.045 m travel per finger, a fruit of diameter d stops the fingers at closure (0.10 - d) / 0.09,
# 0.22-0.44 for 6-8 cm tomatoes and 0.26-0.28 for 75-77 mm citrus, inside [contact_closure_min 0.08,
# fruit_closure_max 0.85]. Put a robot's own values here, e.g.  debounce_count: 4  (readings).
/**:
  ros__parameters:
    # The simulated grasp exists once both fingers touch the fruit (picker_world.gripper) and joint_states
    # come at 100 Hz: 6 readings without motion confirm the stall; the default 0.15 s is for a slower sensor.
    stall_time_s: 0.06
