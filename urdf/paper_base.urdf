<?xml version="1.0"?>
<!-- Base of the "paper" robot (Singh & Krishna 2015, section 6; see mm_fac.conventions).
     Frame B = link `chassis`: origin at the chassis centre of mass, x forward, y left, z up.
     The chassis carries the base's whole mass; wheels are visuals on massless contact frames. -->
<robot name="paper_base">
  <material name="chassis_grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="wheel_black"><color rgba="0.1 0.1 0.1 1"/></material>

  <link name="chassis">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="10.0"/>
      <!-- uniform box 1.2 m cube: m (a^2 + b^2) / 12 = 10 * (1.44 + 1.44) / 12 -->
      <inertia ixx="2.4" ixy="0" ixz="0" iyy="2.4" iyz="0" izz="2.4"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="1.2 1.2 1.2"/></geometry>
      <material name="chassis_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="1.2 1.2 1.2"/></geometry>
    </collision>
  </link>

  <!-- Wheel contact frames, project wheel order 1 FL, 2 RL, 3 RR, 4 FR (counter-clockwise from
       above). Massless (no <inertial>). The wheel cylinder (axis along B's y, radius 0.15 m)
       is a visual whose bottom touches the contact point. -->
  <link name="wheel_front_left_contact">
    <visual>
      <origin xyz="0 0 0.15" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.15" length="0.1"/></geometry>
      <material name="wheel_black"/>
    </visual>
  </link>
  <joint name="wheel_front_left_contact_joint" type="fixed">
    <parent link="chassis"/>
    <child link="wheel_front_left_contact"/>
    <origin xyz="0.6 0.6 -0.6" rpy="0 0 0"/>
  </joint>

  <link name="wheel_rear_left_contact">
    <visual>
      <origin xyz="0 0 0.15" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.15" length="0.1"/></geometry>
      <material name="wheel_black"/>
    </visual>
  </link>
  <joint name="wheel_rear_left_contact_joint" type="fixed">
    <parent link="chassis"/>
    <child link="wheel_rear_left_contact"/>
    <origin xyz="-0.6 0.6 -0.6" rpy="0 0 0"/>
  </joint>

  <link name="wheel_rear_right_contact">
    <visual>
      <origin xyz="0 0 0.15" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.15" length="0.1"/></geometry>
      <material name="wheel_black"/>
    </visual>
  </link>
  <joint name="wheel_rear_right_contact_joint" type="fixed">
    <parent link="chassis"/>
    <child link="wheel_rear_right_contact"/>
    <origin xyz="-0.6 -0.6 -0.6" rpy="0 0 0"/>
  </joint>

  <link name="wheel_front_right_contact">
    <visual>
      <origin xyz="0 0 0.15" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.15" length="0.1"/></geometry>
      <material name="wheel_black"/>
    </visual>
  </link>
  <joint name="wheel_front_right_contact_joint" type="fixed">
    <parent link="chassis"/>
    <child link="wheel_front_right_contact"/>
    <origin xyz="0.6 -0.6 -0.6" rpy="0 0 0"/>
  </joint>

  <!-- Arm mount: centre of the chassis top face. Massless. -->
  <link name="arm_mount"/>
  <joint name="arm_mount_frame_joint" type="fixed">
    <parent link="chassis"/>
    <child link="arm_mount"/>
    <origin xyz="0 0 0.6" rpy="0 0 0"/>
  </joint>
</robot>
