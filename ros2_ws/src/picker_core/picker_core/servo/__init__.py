"""Visual-servo laws, their joint mapping, the shared servo loop and the papers reproduction (no rclpy)."""
