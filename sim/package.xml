<?xml version="1.0"?>
<package format="3">
  <name>picker_world</name>
  <version>0.1.0</version>
  <description>PyBullet world, robot description and seeded scenarios (pure Python, no rclpy).</description>
  <maintainer email="picker@example.org">Global-Local Picker developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>picker_core</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
