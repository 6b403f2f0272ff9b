<?xml version="1.0"?>
<!-- GENERATED from paper_base.urdf + paper_arm.urdf (see README.md); the arm is attached
     by the fixed joint `arm_mount_joint` at the base frame `arm_mount`, (0, 0, 0.6) m in B.
     tests/test_robot.py checks it equals load_robot("paper"). Do not edit by hand. -->
<robot name="paper_mobile_manipulator">
  <!-- ===== base (paper_base.urdf) ===== -->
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
  <!-- ===== mount ===== -->
  <joint name="arm_mount_joint" type="fixed">
    <parent link="arm_mount"/>
    <child link="arm_base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- ===== arm (paper_arm.urdf) ===== -->
  <material name="arm_orange"><color rgba="0.9 0.5 0.1 1"/></material>
  <material name="arm_blue"><color rgba="0.2 0.4 0.8 1"/></material>

  <!-- D-H frame 0: massless root. -->
  <link name="arm_base"/>

  <!-- T01 = RotZ(phi1) TransZ(0.40) = TransZ(0.40) RotZ(phi1) -->
  <joint name="arm_joint1" type="revolute">
    <parent link="arm_base"/>
    <child link="arm_link1"/>
    <origin xyz="0 0 0.40" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="3.0" effort="100.0"/>
  </joint>

  <!-- Link 1: the 0.40 m column below frame 1; the inertial frame's x is along the column
       (frame 1's z), i.e. rotated by -pi/2 about y. -->
  <link name="arm_link1">
    <inertial>
      <origin xyz="0 0 -0.2" rpy="0 -1.5707963267948966 0"/>
      <mass value="0.5"/>
      <inertia ixx="75e-6" ixy="0" ixz="0" iyy="2.5e-3" iyz="0" izz="2.5e-3"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.2" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.40"/></geometry>
      <material name="arm_orange"/>
    </visual>
  </link>

  <!-- Link 2: the 0.75 m offset along x1, rigidly fixed to frame 1. -->
  <joint name="arm_link2_fixed" type="fixed">
    <parent link="arm_link1"/>
    <child link="arm_link2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="arm_link2">
    <inertial>
      <origin xyz="0.375 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="75e-6" ixy="0" ixz="0" iyy="2.5e-3" iyz="0" izz="2.5e-3"/>
    </inertial>
    <visual>
      <origin xyz="0.375 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.75"/></geometry>
      <material name="arm_orange"/>
    </visual>
  </link>

  <!-- T12 = RotX(pi/2) TransX(0.75) RotZ(phi2) = TransX(0.75) RotX(pi/2) RotZ(phi2) -->
  <joint name="arm_joint2" type="revolute">
    <parent link="arm_link2"/>
    <child link="arm_link3"/>
    <origin xyz="0.75 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="3.0" effort="100.0"/>
  </joint>

  <!-- Link 3: the 0.75 m forearm along x2 (D-H frame 2). -->
  <link name="arm_link3">
    <inertial>
      <origin xyz="0.375 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="75e-6" ixy="0" ixz="0" iyy="2.5e-3" iyz="0" izz="2.5e-3"/>
    </inertial>
    <visual>
      <origin xyz="0.375 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="0.75"/></geometry>
      <material name="arm_blue"/>
    </visual>
  </link>

  <!-- T23 = TransX(0.75): the tool frame at the forearm tip. Massless. -->
  <joint name="arm_tool_fixed" type="fixed">
    <parent link="arm_link3"/>
    <child link="arm_tool"/>
    <origin xyz="0.75 0 0" rpy="0 0 0"/>
  </joint>
  <link name="arm_tool">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="arm_blue"/>
    </visual>
  </link>
</robot>
