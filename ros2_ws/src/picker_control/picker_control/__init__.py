"""Local control nodes: arm visual servo (Pick action server) and gripper trigger."""
