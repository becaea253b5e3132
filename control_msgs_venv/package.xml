<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>control_msgs</name>
  <version>5.8.0</version>
  <description>
    The three definitions of ros-controls/control_msgs (branch jazzy, 5.8.0) the gripper suite
    serves, for a venv without ROS: make setup builds them only when no control_msgs is
    installed. A copy: on a ROS install the system's control_msgs is used (COLCON_IGNORE).
  </description>
  <maintainer email="gripper@example.org">Gripper suite developers</maintainer>
  <license>BSD-3-Clause</license>
  <url type="repository">https://github.com/ros-controls/control_msgs</url>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>service_msgs</depend>
  <depend>action_msgs</depend>
  <depend>unique_identifier_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
