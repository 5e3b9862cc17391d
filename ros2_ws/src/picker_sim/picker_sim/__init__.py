"""sim_bridge: the PyBullet world as a ROS 2 node."""
