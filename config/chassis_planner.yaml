# Parameters of the `chassis_planner` node that differ from their defaults (ros2 params-file format).
# Every parameter, its default, range and meaning is defined once on the planner's dataclasses:
# picker_core.planning.config.HarvestParams, fruit_map.FusionConfig, chassis.DriveLimits, cruise.CruiseParams
# and NodeParams in picker_planning/chassis_planner_node.py (`ros2 param describe` shows the same).
# Geometry (pick box, lift range, arm base, joint speeds, camera mount) comes from robot.yaml; the aisle
# layout and global_source are set per scenario by scripts/harvest.sh and scripts/start_all.sh.
/**:
  ros__parameters:
    pick_order: optimised         # shortest joint-space tour within a stop (lift included), not Shi's A..B, D..C
    lateral_slack_m: 0.07         # accept fruit up to 0.07 m beyond the pick box's |y| (m): the arm reaches 0.57 m
    lift_settle_s: 0.1            # wait after the lift arrives (s): the simulated lift stops without oscillation
    survey_while_driving: true    # surveys after an aisle's first are lift sweeps during the next drive
    max_sweeps_per_drive: 2       # a drive may run two survey spacings, sweeping the survey due on the way
    max_speed: 0.6                # chassis speed limit (m/s), robot.yaml's chassis limit
    max_accel: 0.8                # chassis acceleration limit (m/s^2), robot.yaml's chassis limit
