<?xml version="1.0"?>
<package format="3">
  <name>picker_compat</name>
  <version>0.1.0</version>
  <description>What a pip-only ROS 2 Jazzy install lacks: a fallback ros2 CLI (the genuine ros2cli is not on PyPI).</description>
  <maintainer email="picker@example.org">Global-Local Picker developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>picker_bag</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
