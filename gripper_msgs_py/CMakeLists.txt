cmake_minimum_required(VERSION 3.8)
project(gripper_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(action_msgs REQUIRED)
find_package(unique_identifier_msgs REQUIRED)

# The same files venv_build.py generates from in a virtual environment.
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/SensorReadings.msg"
  "msg/ArmatureCommand.msg"
  "msg/FingerContact.msg"
  "msg/ContactEstimate.msg"
  "msg/GripperState.msg"
  "msg/SimGroundTruth.msg"
  "msg/IdentifiedPlant.msg"
  "srv/SetOpening.srv"
  "srv/SetForce.srv"
  "action/GripperCommand.action"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs action_msgs unique_identifier_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
