<?xml version="1.0"?>
<package format="3">
  <name>picker_common</name>
  <version>0.1.0</version>
  <description>Shared node toolkit: typed parameters, image conversion, QoS profiles, TF helpers.</description>
  <maintainer email="picker@example.org">Global-Local Picker developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>picker_core</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
