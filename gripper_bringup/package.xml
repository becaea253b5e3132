<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gripper_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the gripper suite: the gripper command, the launch file, the demo, the recorder and the process group.</description>
  <maintainer email="gripper@example.org">Gripper suite developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>gripper_msgs</exec_depend>
  <exec_depend>gripper_description</exec_depend>
  <exec_depend>gripper_driver</exec_depend>
  <exec_depend>gripper_estimation</exec_depend>
  <exec_depend>gripper_control</exec_depend>
  <exec_depend>gripper_sim</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <exec_depend>gripper_common</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>xacro</exec_depend>
  <!-- mcap and mcap-ros2-support (the recorder/replay) have no rosdep key: pip, requirements.txt -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
