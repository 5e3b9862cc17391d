"""rosbag2 bags (metadata.yaml v9 + MCAP): writing, reading, recovery, playback, and the recorder and player.

Without rclpy (offline analysis, tests, recovery): `writer`, `reader`, `recover`, `playback`, `recorder`
(the recorder's queue and writer thread), `qos`, `types`, `info`, `node_params`. The ROS nodes
`recorder_node` and `player_node` (console scripts `recorder` and `player`) are thin adapters over them,
with `rclpy_conv` for their QoS and message-class conversions.
"""
