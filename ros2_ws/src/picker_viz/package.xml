<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>picker_viz</name>
  <version>0.1.0</version>
  <description>What a viewer shows: robot_description from config/robot.yaml, MarkerArrays of fruit, tracks, stops, the pick box and the path, and an optional Foxglove WebSocket live view.</description>
  <maintainer email="picker@example.org">Global-Local Picker developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>picker_interfaces</exec_depend>
  <exec_depend>picker_common</exec_depend>
  <exec_depend>picker_core</exec_depend>
  <exec_depend>picker_world</exec_depend>
  <exec_depend>picker_bag</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
