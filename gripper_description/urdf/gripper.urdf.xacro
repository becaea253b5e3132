<?xml version="1.0"?>
<!-- The NASA gripper as a xacro macro:
    <xacro:gripper prefix="left_" parent="tool0" xyz="0 0 0" rpy="0 0 0"/>
  (parent empty: no mount joint, ${prefix}gripper_base is a root).

  Frames (every name starts with the prefix):
    ${prefix}gripper_base      the mount: z from the mounting face towards the finger tips,
                               y the closing axis (finger 1 on +y), x = y cross z
    ${prefix}gripper           the grasp centre, midway between the face centres (no motion)
    ${prefix}gripper_finger1   finger 1's face frame, the frame of finger1/wrench and contact:
    ${prefix}gripper_finger2   z normal to the face into the object, y along the beam from the face
                               centre towards the tip, x = y cross z, origin at the face centre

  Joints: the one actuated joint is ${prefix}gripper_opening, the joint the controller publishes
  on joint_states: position = opening, the distance between the finger faces (m), within the
  stroke of config/gripper.yaml. The rack and pinion moves both fingers by half the opening
  change each, in opposite directions; so ${prefix}gripper_finger2_joint (finger 2 relative to
  the mount) mimics it with multiplier -0.5, and the opening joint carries finger 1 relative to
  finger 2, which puts both faces at -/+ opening/2 about the grasp centre.

  Limits from the description (config/gripper.yaml, the file description.py loads):
    lower, upper = stroke.min_opening_m, stroke.max_opening_m
    velocity     = free-running speed at the largest voltage, c1 U / c2 = U l / (2 pi k_b)
                   (GripperDescription.free_speed_m_per_s)
    effort       = blocked force at the largest voltage, mu rho (2 pi / l) k_i U / R_a
                   (GripperDescription.blocked_force_n_per_v * motor.max_voltage_v)
  tests/description/test_urdf.py checks them against description.py.

  The mount and the finger beams are boxes sized from the beam section and face of the
  description; the body and its height above the mount are illustrative (not in the report). -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <!-- beside this file in the source tree and in share/gripper_description alike -->
  <!-- (abs_filename is relative to the current directory when xacro was given a relative path) -->
  <xacro:property name="_gripper_yaml" lazy_eval="false"
                  value="${xacro.abs_filename('../config/gripper.yaml')}"/>
  <xacro:property name="_gripper_cwd" lazy_eval="false" value="$(cwd)"/>
  <xacro:property name="gripper_description_file" lazy_eval="false"
                  value="${_gripper_yaml if _gripper_yaml.startswith('/') else _gripper_cwd + '/' + _gripper_yaml}"/>

  <xacro:macro name="gripper"
               params="prefix:='' parent:='' xyz:='0 0 0' rpy:='0 0 0' description_file:=''">
    <xacro:property name="d"
                    value="${xacro.load_yaml(description_file or gripper_description_file)}"/>
    <xacro:property name="min_opening" value="${d['stroke']['min_opening_m']['value']}"/>
    <xacro:property name="max_opening" value="${d['stroke']['max_opening_m']['value']}"/>
    <xacro:property name="lead" value="${d['transmission']['screw_lead_m']['value']}"/>
    <xacro:property name="max_voltage" value="${d['motor']['max_voltage_v']['value']}"/>
    <xacro:property name="free_speed"
                    value="${max_voltage * lead / (2 * pi * d['motor']['back_emf_constant_v_s_per_rad']['value'])}"/>
    <xacro:property name="blocked_force"
                    value="${d['transmission']['screw_efficiency']['value'] * d['transmission']['rack_pinion_efficiency']['value'] * 2 * pi / lead * d['motor']['torque_constant_nm_per_a']['value'] * max_voltage / d['motor']['armature_resistance_ohm']['value']}"/>
    <!-- finger beam: width a along x, depth b along the closing axis; the face on the beam -->
    <xacro:property name="beam_width" value="${d['beam']['width_m']['value']}"/>
    <xacro:property name="beam_depth" value="${d['beam']['depth_m']['value']}"/>
    <xacro:property name="face_length" value="${d['beam']['face_length_m']['value']}"/>
    <xacro:property name="face_width" value="${d['beam']['face_width_m']['value']}"/>
    <xacro:property name="face_centre_y" value="${d['beam']['face_centre_y_m']['value']}"/>
    <!-- illustrative body: the lower front gauge sits at the beam root, on the body's top -->
    <xacro:property name="body_height" value="0.04"/>
    <xacro:property name="body_length" value="${max_opening + 2 * beam_depth + 0.01}"/>
    <xacro:property name="body_width" value="0.05"/>
    <xacro:property name="face_height" value="${body_height + face_centre_y}"/>
    <xacro:property name="beam_length" value="${face_centre_y + face_length / 2}"/>

    <link name="${prefix}gripper_base">
      <visual>
        <origin xyz="0 0 ${body_height / 2}"/>
        <geometry><box size="${body_width} ${body_length} ${body_height}"/></geometry>
      </visual>
      <collision>
        <origin xyz="0 0 ${body_height / 2}"/>
        <geometry><box size="${body_width} ${body_length} ${body_height}"/></geometry>
      </collision>
    </link>

    <xacro:if value="${parent != ''}">
      <joint name="${prefix}gripper_mount_joint" type="fixed">
        <parent link="${parent}"/>
        <child link="${prefix}gripper_base"/>
        <origin xyz="${xyz}" rpy="${rpy}"/>
      </joint>
    </xacro:if>

    <link name="${prefix}gripper"/>
    <joint name="${prefix}gripper_centre_joint" type="fixed">
      <parent link="${prefix}gripper_base"/>
      <child link="${prefix}gripper"/>
      <origin xyz="0 0 ${face_height}"/>
    </joint>

    <!-- One finger link: origin at its face centre, axes of the mount; side +1 (finger 1,
         beam behind the face on +y) or -1 (finger 2). -->
    <xacro:macro name="gripper_finger" params="number side">
      <link name="${prefix}gripper_finger${number}_link">
        <visual>
          <origin xyz="0 ${side * beam_depth / 2} ${(face_length / 2 - face_centre_y) / 2}"/>
          <geometry><box size="${beam_width} ${beam_depth} ${beam_length}"/></geometry>
        </visual>
        <collision>
          <origin xyz="0 ${side * beam_depth / 2} ${(face_length / 2 - face_centre_y) / 2}"/>
          <geometry><box size="${beam_width} ${beam_depth} ${beam_length}"/></geometry>
        </collision>
      </link>
      <link name="${prefix}gripper_finger${number}"/>
      <!-- the face frame: z = -side * y_mount (into the object), y = z_mount (to the tip) -->
      <joint name="${prefix}gripper_finger${number}_face_joint" type="fixed">
        <parent link="${prefix}gripper_finger${number}_link"/>
        <child link="${prefix}gripper_finger${number}"/>
        <origin rpy="${pi / 2} 0 ${0 if side > 0 else pi}"/>
      </joint>
    </xacro:macro>

    <xacro:gripper_finger number="1" side="1"/>
    <xacro:gripper_finger number="2" side="-1"/>

    <joint name="${prefix}gripper_finger2_joint" type="prismatic">
      <parent link="${prefix}gripper_base"/>
      <child link="${prefix}gripper_finger2_link"/>
      <origin xyz="0 0 ${face_height}"/>
      <axis xyz="0 1 0"/>
      <limit lower="${-max_opening / 2}" upper="${-min_opening / 2}"
             velocity="${free_speed / 2}" effort="${blocked_force}"/>
      <mimic joint="${prefix}gripper_opening" multiplier="-0.5" offset="0"/>
    </joint>

    <joint name="${prefix}gripper_opening" type="prismatic">
      <parent link="${prefix}gripper_finger2_link"/>
      <child link="${prefix}gripper_finger1_link"/>
      <axis xyz="0 1 0"/>
      <limit lower="${min_opening}" upper="${max_opening}"
             velocity="${free_speed}" effort="${blocked_force}"/>
    </joint>
  </xacro:macro>

</robot>
