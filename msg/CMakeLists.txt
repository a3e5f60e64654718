cmake_minimum_required(VERSION 3.8)
project(mini_decision_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Touch.msg"
  "msg/AgendaEvent.msg"
  "msg/ActionCommand.msg"
  "msg/DecisionState.msg"
  "msg/BehaviourReport.msg"
  "action/Behave.action"
  DEPENDENCIES std_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
