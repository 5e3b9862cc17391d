"""Motion at the robot's limits: time-optimal profiles (profile) and the kinematic lower bound of a pick
and an aisle (bound). Pure, no rclpy."""
