"""What a pip-only install lacks and a stock Jazzy install has: the fallback `ros2` CLI (`ros2cli`).

Built by scripts/setup.sh only where no genuine `ros2` command exists; nothing in the robot's graph imports
it. Its sibling compat/tf2_msgs (the tf2_msgs/TFMessage interface) is built only where tf2_msgs is missing.
"""
