cmake_minimum_required(VERSION 3.8)
project(cpf_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/UavState.msg"
  "msg/LoadState.msg"
  "msg/SystemState.msg"
  "msg/ForceCommand.msg"
  "msg/PathParameter.msg"
  "msg/AgentStatus.msg"
  "msg/SpeedPhase.msg"
  "msg/FormationSlot.msg"
  "msg/Mission.msg"
  "msg/CommGraph.msg"
  "srv/SetCommGraph.srv"
  "srv/InjectFault.srv"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
