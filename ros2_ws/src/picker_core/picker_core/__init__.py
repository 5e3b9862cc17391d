"""Pure algorithms (no rclpy): camera model, segmentation, ranging, kinematics, servo laws, planning, gripper logic, bag analysis."""
