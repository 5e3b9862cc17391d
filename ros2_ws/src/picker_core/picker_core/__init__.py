"""Pure algorithms (no rclpy): camera, segmentation, ranging, kinematics, servo laws, planning, gripper logic."""
