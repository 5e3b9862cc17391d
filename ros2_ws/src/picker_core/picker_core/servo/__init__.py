"""Visual servoing and the Pick action, pure (no rclpy): laws, joint mapping, the servo loop, hand-camera
features and tracking, the pick poses and sequencer, the arm's parameters (arm_config) and its state across
goals (session), and the papers' reproduction."""
