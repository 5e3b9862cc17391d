"""Bag tools without rclpy: rosbag2 (metadata.yaml v9 + MCAP) writing, reading, recovery and playback plans.

The ROS nodes (`recorder_node`, `player_node`) and the fallback `ros2` CLI are thin adapters over these
modules; everything here runs without a ROS graph (offline analysis, tests, recovery).
"""
