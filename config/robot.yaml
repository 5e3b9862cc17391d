# Robot geometry shared by the simulator (URDF is generated from it) and by the controllers.
# SI units (m, rad). Frames: base_link = chassis centre on the ground, x forward, y left, z up.
chassis:
  length: 0.70
  width: 0.44
  height: 0.22          # box from z=0.08 (wheel radius) to 0.30
  wheel_radius: 0.08
  max_linear_speed: 0.6     # m/s
  max_angular_speed: 1.0    # rad/s
  max_linear_accel: 0.8     # m/s^2
lift:
  origin_xyz: [0.0, 0.0, 0.12]   # lift_link origin in base_link at lift_joint = 0
  range: [0.0, 1.2]
  max_speed: 0.5                  # m/s
arm:
  base_offset_xyz: [0.0, 0.0, 0.03]   # arm_base_link in lift_link (arm base at z = 0.15 + lift)
  # Shi Table 1 D-H (a in metres: the paper prints mm but the 30-50 cm pick box needs cm).
  d1: 0.08
  a2: 0.32
  a3: 0.29
  a4: 0.13
  # Joint ranges (rad). Waist: deliberate deviation from Table 1's [-80, 80] deg, which can neither reach
  # both sides of the aisle nor the bin behind the arm: +-172 deg; zero points forward (+x), +90 deg left.
  waist_range: [-3.0, 3.0]
  shoulder_range: [0.8727, 2.2689]   # [50, 130] deg
  elbow_range: [-2.2689, -1.0472]    # [-130, -60] deg
  wrist_range: [-1.3963, 1.3963]     # [-80, 80] deg
  max_joint_speed: [0.5, 1.5, 1.2, 1.5, 2.0]   # lift m/s, then rad/s; order lift, waist, shoulder, elbow, wrist
gripper:
  finger_travel: 0.045      # m per finger from open to fully closed
  finger_speed: 0.15        # m/s
  open_gap: 0.10            # m between fingers when open (fruit 6-8 cm fits)
  palm_offset: 0.0          # palm centre = DH frame 4 origin (end of a4)
  beam_trigger_distance: 0.01   # photoelectric switch, Shi l = 1 cm
stereo:
  # Shi's binocular camera (Table 2, rounded, identical left/right in simulation), on the lift platform
  # 0.20 m ahead of the arm base with axes aligned to it (Shi eq. 4).
  offset_from_arm_base_xyz: [0.20, 0.0, 0.0]
  baseline: 0.0624
  width: 1280
  height: 720
  fx: 1199.0
  fy: 1199.0
fixed_camera:
  # Mehta & Burks' camera (640x480, fx 833.57, fy 767.02) on a chassis mast, looking forward. It sits at
  # the right chassis edge: on the centre line it would fill the stereo pair's view at lift 0.8 m. Pitched
  # up 0.12 rad (6.9 deg): level, its +-17 deg vertical view would see a fruit 1.45 m high (the highest
  # reachable citrus) only from 1.6 m ahead or farther.
  xyz_in_base_link: [0.30, -0.18, 0.95]
  rpy_in_base_link: [0.0, -0.12, 0.0]   # rad; negative pitch = optical axis up
  width: 640
  height: 480
  fx: 833.57
  fy: 767.02
hand_camera:
  # At the palm centre, optical axis along the approach axis (DH x4).
  width: 320
  height: 240
  hfov_deg: 70.0
