<?xml version="1.0"?>
<package format="3">
  <name>picker_bag</name>
  <version>0.1.0</version>
  <description>rosbag2 (MCAP) bags: writer, reader, recovery, playback, and the recorder and player nodes.</description>
  <maintainer email="picker@example.org">Global-Local Picker developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>picker_common</exec_depend>
  <exec_depend>picker_core</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
