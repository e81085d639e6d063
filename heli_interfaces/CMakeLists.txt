cmake_minimum_required(VERSION 3.8)
project(heli_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/MotorVoltages.msg"
  "msg/ControllerState.msg"
  "msg/FaultDescription.msg"
  "msg/Fault.msg"
  "msg/FaultState.msg"
  "msg/FdiState.msg"
  "srv/InjectFault.srv"
  "srv/ClearFaults.srv"
  DEPENDENCIES std_msgs builtin_interfaces
)

# The .msg/.srv text is also installed where heli_record finds it, so bags carry the definitions.
ament_export_dependencies(rosidl_default_runtime)
ament_package()
