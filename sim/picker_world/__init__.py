"""PyBullet greenhouse world, robot description and scenarios (pure Python, no rclpy)."""
