cmake_minimum_required(VERSION 3.8)
project(uav_prop_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/FlightCondition.msg"
  "msg/AerodynamicsState.msg"
  "msg/PropellerState.msg"
  "msg/MotorState.msg"
  "msg/EscState.msg"
  "msg/BatteryCircuitState.msg"
  "msg/PropulsionState.msg"
  "msg/EnduranceEstimate.msg"
  "msg/EstimatorState.msg"
  "msg/MissionLeg.msg"
  "msg/MissionPlan.msg"
  "msg/NavigationState.msg"
  "msg/PlanForecast.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
