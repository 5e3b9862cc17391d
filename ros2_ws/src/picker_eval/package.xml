<?xml version="1.0"?>
<package format="3">
  <name>picker_eval</name>
  <version>0.1.0</version>
  <description>Evaluation and run control: bag analysis and reports, benchmarks, harvest runs, calibration.</description>
  <maintainer email="picker@example.org">Global-Local Picker developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>picker_bag</exec_depend>
  <exec_depend>picker_common</exec_depend>
  <exec_depend>picker_core</exec_depend>
  <exec_depend>picker_interfaces</exec_depend>
  <exec_depend>picker_world</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
