<?xml version="1.0"?>
<package format="3">
  <name>picker_core</name>
  <version>0.1.0</version>
  <description>Pure algorithms (no rclpy): camera model, segmentation, ranging, kinematics, servo laws, planning, gripper logic, bag analysis.</description>
  <maintainer email="picker@example.org">Global-Local Picker developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
