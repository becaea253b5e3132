<?xml version="1.0"?>
<!-- One gripper: xacro gripper.xacro [prefix:=left_] [description_file:=FILE]. The launch file's
     description:=true expands this for robot_state_publisher. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="gripper">
  <xacro:arg name="prefix" default=""/>
  <!-- empty: the config/gripper.yaml installed beside the urdf folder -->
  <xacro:arg name="description_file" default=""/>
  <xacro:include filename="gripper.urdf.xacro"/>
  <xacro:gripper prefix="$(arg prefix)" description_file="$(arg description_file)"/>
</robot>
