# Parameters of the `chassis_planner` node (picker_planning/chassis_planner_node.py), ros2 params-file format.
# Geometry (pick box, lift range, arm base height, joint speeds) comes from robot.yaml; the greenhouse map
# (aisle centre lines, x extent) must match the scenario: greenhouse_tomato has aisle k at y = 0.8 k and
# fruit at x = 0.1 .. aisle_length - 0.1, so aisles run from x = -1.1 (the first reliable survey view
# starts 1.05 m ahead of the arm base) to aisle_length + 1.1 (the same for the way back).
/**:
  ros__parameters:
    global_source: stereo         # stereo | fixed | both (fused)
    aisle_centres_y: [0.0]        # map y of each aisle, in cruise order
    aisle_x_range: [-1.1, 7.1]    # map x of the aisle ends (m)
    serpentine: true
    # shi (right A..B, then left D..C) | optimised (shortest joint-space tour, lift included). Greenhouse seed 0
    # (2026-12-17, one run each): optimised 13.1 s per fruit (pre-positioning 1.50 s), shi 13.8 s (1.83 s).
    pick_order: optimised
    # Survey: the stereo camera rides on the lift (z = 0.15 + lift) and sees +-16.7 deg vertically; these
    # three heights cover fruit at 0.30-1.60 m from 1.05 m to 1.8 m ahead of the arm base.
    survey_lifts: [0.35, 0.80, 1.20]
    # Max travel between surveys: the depth of that band. Tried 1.1 m (2026-12-17, night): seed 0 0.941 (16/17),
    # 9.6 s and 0.824 (14/17), 11.1 s (fruit near the aisle start and high ones never detected) against 1.0,
    # 10.8 s at 0.75; seed 1 0.90, 10.3 s vs 0.90, 11.0 s. Not kept: the views matter more than the seconds.
    survey_spacing_m: 0.75
    # With the fixed camera as a source (one view per survey, size-prior depth): citrus seed 0 gave 0.733 at
    # 1.1 m and 0.80 at 0.75 m (2026-12-17, one run each); used when it is smaller than survey_spacing_m.
    fixed_survey_spacing_m: 0.75
    # After picks at a stop, survey again from look_back_m back (fruit hidden behind the picked ones). Off:
    # on Shi's hanger 0.75 m raised the harvest from 15/20 to 19/20 red fruit, on the greenhouse (seed 0) it
    # doubled the time per fruit (38.9 s vs 22.3 s) without a better success rate in that run.
    look_back_m: 0.0
    max_look_backs: 1
    # A fruit the arm cannot reach from its stop (low fruit close to the row: elbow limit with the horizontal
    # approach inside the box) and that no later stop puts at the box's rear edge gets a stop of its own, up to
    # reposition_max_m along the aisle, where the reach check passes reposition_margin_m deep (seed 1,
    # 2026-12-17: tomato_040 at x = -0.18 m, reachable from x <= -0.24 m, had been failed UNREACHABLE).
    reposition_max_m: 0.30
    reposition_margin_m: 0.02
    # Detections farther ahead of the arm base are ignored. Stereo: in the greenhouse runs of 2026-12-17 (seeds
    # 0/1) every detection up to 3.2 m ahead matched a fruit within 5 cm with the right stage (median error
    # 0.2-0.8 cm), and fruit hidden from the 1.05-1.8 m band were seen only from 2.3-2.4 m; beyond 3.4 m
    # errors grow to 1.5-3 cm and some detections match nothing. The fixed camera (0.3 m ahead, 0.95 m up,
    # +-17 deg vertically) takes in low citrus fruit (0.6-0.7 m) only from 2.1 m ahead, so at 2.2 m they were
    # seen in a 0.1 m band and mostly missed. Citrus seeds 0-2 (2026-12-17 late): 2.2 m 35/51 (11 never
    # detected), 2.6 m 40/51 (5); its detections match a fruit within 10 cm 0.83-0.87 up to 2.2 m, 0.61-0.65
    # at 2.2-2.6 m (far tracks get one attempt, far_range_m).
    max_observation_range_m: 2.6
    stereo_max_observation_range_m: 3.0
    window_margin_m: 0.02         # plan on the pick box shrunk by 2 cm at both x ends
    # Accept fruit this far beyond the box's |y| range (estimate noise, and the arm reaches 0.57 m; the
    # evaluator counts fruit up to 0.55 m as reachable): citrus fruit sit at 0.46-0.54 m. The reach check decides.
    # 0.07 (to the arm's reach): at 0.06 citrus seed 1 skipped orange_041, estimated at 0.56 m, in every batch;
    # at 0.07 it was picked (seeds 0-2, 2026-12-18: 13/15, 15/16, 16/20 = 0.863; at 0.06 0.863 and 0.784).
    lateral_slack_m: 0.07
    lift_tolerance_m: 0.01
    lift_settle_s: 0.1            # the lift stops without oscillation (kinematic in the simulator)
    # The middle survey view is captured as the lift passes it (the simulator renders at the request's tick and
    # perception looks /tf up at the image stamp). A real camera that blurs or is not synchronised: false.
    capture_while_lifting: true
    # Survey while driving: a due survey (or one due within moving_survey_lead_m) is taken on the next drive,
    # the lift sweeping the survey heights and each view captured as the lift passes it, the chassis moving;
    # perception ranges each frame with /tf at its stamp and the planner places its array with the odom pose at
    # that stamp. Greenhouse seeds 0-2 (2026-12-18, the arm's trajectories at full speed), two batches each:
    # 8.75 and 9.24 s per fruit, 111/116 = 0.957, against 9.48 and 10.28 s, 112/116 = 0.966 with every survey at
    # rest (survey phase 33-38 s per run -> 4 s, one at the aisle start; the chassis stands 8-10 s per run
    # waiting for sweeps to end, as the lift moves only once the arm has stowed). A sweep's views spread along
    # the aisle, so a height can go up to ~1.5 m unseen (0.75 at rest): fruit never detected were 2 and 3 per
    # batch, against 2 and 2 at rest; bounding it made the chassis wait (9.8 s, 0.948: not kept). A camera that
    # blurs or is not synchronised with /tf and odom: false.
    survey_while_driving: true
    moving_survey_lead_m: 0.2
    lift_timeout_s: 6.0
    survey_timeout_s: 4.0
    # Decide as soon as a survey's last view is captured (the cameras render on request); its arrays are fused
    # when they come, with the pose they were taken from (in the seed 0 bag no picked fruit was first seen by
    # the survey just before its pick). A survey still waits when the previous one got no arrays, or when a
    # camera has no capture service (streaming).
    decide_before_arrays: true
    late_array_timeout_s: 15.0
    odom_timeout_s: 0.5
    stop_tolerance_m: 0.01
    max_attempts: 2
    retry_codes: [LOST_TARGET, TIMEOUT, GRIP_FAILED, DROPPED]
    pick_timeout_s: 120.0
    # The robot's limits (robot.yaml chassis: 0.6 m/s, 0.8 m/s^2; the planner brakes at 0.8 x max_accel). In a
    # point-mass model with 0.1 s latency, 0.05-0.75 m legs take 10.2 s in all at 0.6/0.8 with k_stop 5, against
    # 12.9 s at 0.5/0.7 with k_stop 3 (the last centimetres dominated: speed = k_stop x distance).
    max_speed: 0.6
    max_accel: 0.8
    k_stop: 5.0
    max_yaw_rate: 0.8
    max_yaw_accel: 2.0
    gate_m: [0.05, 0.035, 0.035]  # association gate (map x = aisle / depth direction, y, z)
    depth_gate_per_m2: 0.01       # x gate for views from far: 0.01 * range^2 (4.8 cm at 2.2 m, 9 cm at 3 m)
    duplicate_fraction: 0.75      # tracks closer than 0.75 diameter are one fruit (touching fruit: 1 diameter)
    # A track seen only from farther ahead than far_range_m (m, not 3-D range) needs far_min_observations views
    # and gets far_max_attempts: single far detections were phantoms in dense runs, but requiring two views
    # lost a real fruit per greenhouse run (seed 0, 2026-12-17: tomato_032, seen once from 2.97 m and hidden
    # from every nearer survey); a phantom costs one LOST_TARGET attempt.
    far_range_m: 2.2
    far_min_observations: 1
    far_max_attempts: 1
    stereo_sigma_1m: 0.01
    fixed_sigma_1m: 0.02
    # The fixed camera's size-prior depth is off along its viewing ray, hardly across it (citrus, 2026-12-18:
    # fruit 0.0 cm median / 0.2-1.1 cm p90 off the estimate's ray, 2.6-5.5 cm median and up to 23 cm p90 along
    # it): its detections are gated and fused with that ray (robot.yaml mount), so a view ranged 10-30 cm off
    # joins the fruit's stereo track instead of making a duplicate. Citrus with both sources, seeds 0-2: failed
    # attempts 26 -> 6 per batch (duplicates of fruit already picked), 9.1-9.5 -> 7.8-8.4 s per fruit.
    fixed_ray_fusion: true
    bearing_sigma_rad: 0.005
    ray_gate_sigmas: 3.0
    min_confidence: 0.05
    min_observations: 1            # one capture per survey view: 2 would need a fruit seen from two stops
    # arm_servo ends a pick once the fruit is over the bin and stows the arm itself (stow_after_pick): the lift
    # moves only once the arm is at rest ("idle" at home, or "done"); a drive may start while it stows after a
    # successful pick, not after a failed one.
    wait_for_arm_idle: true
    drive_while_stowing: true
    arm_idle_timeout_s: 6.0
    # Drive to planned picks with the folded arm's lift and waist already at the first pick's pre-position (only
    # when the arm says "idle": folded at home).
    premove_arm: true
    reach_check: true
    control_rate_hz: 20.0
    status_rate_hz: 2.0
    map_frame: map
    base_frame: base_link
    autostart: false
    robot_config_dir: ""
