<?xml version="1.0"?>
<!-- Two-joint arm of the "paper" robot (Singh & Krishna 2015, tables 1-2), Craig's modified D-H:
     T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i).
       joint 1: alpha0 = 0,    a0 = 0,    d1 = 0.40, theta1 = phi1
       joint 2: alpha1 = pi/2, a1 = 0.75, d2 = 0,    theta2 = phi2
       frame 3: alpha2 = 0,    a2 = 0.75 (fixed tool frame)
     Links (0.5 kg, Ixx = 75e-6, Iyy = Izz = 2.5e-3 kg m^2 with x along the link, CoM at the
     midpoint; inertias used as tabled, see mm_fac.conventions):
       arm_link1 = the 0.40 m column (moves with joint 1), D-H frame 1
       arm_link2 = the 0.75 m offset along x1 (moves with joint 1), fixed to frame 1
       arm_link3 = the 0.75 m forearm along x2 (moves with joint 2), D-H frame 2
     arm_base = D-H frame 0, arm_tool = D-H frame 3. -->
<robot name="paper_arm">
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
