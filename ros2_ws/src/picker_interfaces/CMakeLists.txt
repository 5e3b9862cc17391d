cmake_minimum_required(VERSION 3.8)
project(picker_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)


rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Fruit.msg"
  "msg/FruitArray.msg"
  "msg/GripperState.msg"
  "msg/ServoState.msg"
  "msg/Event.msg"
  "msg/AisleProgress.msg"
  "msg/AisleLease.msg"
  "msg/AisleLeases.msg"
  "msg/FleetEvent.msg"
  "srv/ClaimAisle.srv"
  "msg/FruitTrack.msg"
  "msg/FruitTrackArray.msg"
  "msg/PlannerStatus.msg"
  "action/Pick.action"
  DEPENDENCIES std_msgs geometry_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
