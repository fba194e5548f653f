cmake_minimum_required(VERSION 3.16)
project(mtc_planner_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(trajectory_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ArmParameters.msg"
  "msg/PlanRequest.msg"
  "msg/PlanResult.msg"
  "msg/IlcIteration.msg"
  "msg/RolloutStatus.msg"
  "msg/RecorderStatus.msg"
  "srv/ComputePlan.srv"
  "srv/ResetArm.srv"
  "action/PlanMovement.action"
  DEPENDENCIES builtin_interfaces geometry_msgs sensor_msgs trajectory_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
