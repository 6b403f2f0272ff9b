<?xml version="1.0"?>
<!-- Clearpath Husky A200, written for mm_fac from the published numbers of husky/husky
     husky_description (husky.urdf.xacro, wheel.urdf.xacro, decorations.urdf.xacro; commits and
     each number's source in README.md here). Not a copy: meshes are replaced by boxes and
     cylinders, the root is base_footprint (on the ground below base_link), sensors, rails and
     bumpers (massless visuals upstream) are left out.
     Lengths [m], masses [kg], inertias [kg m^2]. -->
<robot name="husky">
  <material name="husky_yellow"><color rgba="0.95 0.75 0.05 1"/></material>
  <material name="husky_dark"><color rgba="0.2 0.2 0.2 1"/></material>
  <material name="wheel_black"><color rgba="0.1 0.1 0.1 1"/></material>

  <!-- on the ground under the robot: base_link is wheel_radius - wheel_vertical_offset =
       0.1651 - 0.03282 = 0.13228 m above it -->
  <link name="base_footprint"/>
  <joint name="base_footprint_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.13228" rpy="0 0 0"/>
  </joint>

  <!-- centre of the bottom plate; collision boxes base_x_size x base_y_size x base_z_size/2
       (lower) and base_x_size*4/5 x base_y_size x base_z_size/2 (upper) -->
  <link name="base_link">
    <visual>
      <origin xyz="0 0 0.061875" rpy="0 0 0"/>
      <geometry><box size="0.9874 0.5709 0.12375"/></geometry>
      <material name="husky_dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.185625" rpy="0 0 0"/>
      <geometry><box size="0.78992 0.5709 0.12375"/></geometry>
      <material name="husky_yellow"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.061875" rpy="0 0 0"/>
      <geometry><box size="0.9874 0.5709 0.12375"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.185625" rpy="0 0 0"/>
      <geometry><box size="0.78992 0.5709 0.12375"/></geometry>
    </collision>
  </link>

  <!-- the chassis' mass and inertia (the wheels' are on the wheel links) -->
  <link name="inertial_link">
    <inertial>
      <origin xyz="-0.00065 -0.085 0.062" rpy="0 0 0"/>
      <mass value="46.034"/>
      <inertia ixx="0.6022" ixy="-0.02364" ixz="-0.1197" iyy="1.7386" iyz="-0.001544"
               izz="2.0296"/>
    </inertial>
  </link>
  <joint name="inertial_joint" type="fixed">
    <parent link="base_link"/>
    <child link="inertial_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- wheels: wheelbase 0.5120, track 0.5708, wheel_vertical_offset 0.03282; radius 0.1651,
       length 0.1143; continuous about y (no velocity limit upstream: the drive limits are in
       husky_ur5.toml) -->
  <link name="front_left_wheel_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.637"/>
      <!-- polar moment 0.04411 about the axle (y); upstream writes it about z -->
      <inertia ixx="0.02467" ixy="0" ixz="0" iyy="0.04411" iyz="0" izz="0.02467"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1651" length="0.1143"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1651" length="0.1143"/></geometry>
    </collision>
  </link>
  <joint name="front_left_wheel" type="continuous">
    <parent link="base_link"/>
    <child link="front_left_wheel_link"/>
    <origin xyz="0.256 0.2854 0.03282" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="front_right_wheel_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.637"/>
      <!-- polar moment 0.04411 about the axle (y); upstream writes it about z -->
      <inertia ixx="0.02467" ixy="0" ixz="0" iyy="0.04411" iyz="0" izz="0.02467"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1651" length="0.1143"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1651" length="0.1143"/></geometry>
    </collision>
  </link>
  <joint name="front_right_wheel" type="continuous">
    <parent link="base_link"/>
    <child link="front_right_wheel_link"/>
    <origin xyz="0.256 -0.2854 0.03282" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="rear_left_wheel_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.637"/>
      <!-- polar moment 0.04411 about the axle (y); upstream writes it about z -->
      <inertia ixx="0.02467" ixy="0" ixz="0" iyy="0.04411" iyz="0" izz="0.02467"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1651" length="0.1143"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1651" length="0.1143"/></geometry>
    </collision>
  </link>
  <joint name="rear_left_wheel" type="continuous">
    <parent link="base_link"/>
    <child link="rear_left_wheel_link"/>
    <origin xyz="-0.256 0.2854 0.03282" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="rear_right_wheel_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.637"/>
      <!-- polar moment 0.04411 about the axle (y); upstream writes it about z -->
      <inertia ixx="0.02467" ixy="0" ixz="0" iyy="0.04411" iyz="0" izz="0.02467"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1651" length="0.1143"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1651" length="0.1143"/></geometry>
    </collision>
  </link>
  <joint name="rear_right_wheel" type="continuous">
    <parent link="base_link"/>
    <child link="rear_right_wheel_link"/>
    <origin xyz="-0.256 -0.2854 0.03282" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>

  <!-- top plate (the arm mount of husky_ur5); the box is upstream's extra collision box for the
       widgets on the plate -->
  <link name="top_plate_link">
    <visual>
      <geometry><box size="0.32 0.41 0.09"/></geometry>
      <material name="husky_dark"/>
    </visual>
    <collision>
      <geometry><box size="0.32 0.41 0.09"/></geometry>
    </collision>
  </link>
  <joint name="top_plate_joint" type="fixed">
    <parent link="base_link"/>
    <child link="top_plate_link"/>
    <origin xyz="0.0812 0 0.245" rpy="0 0 0"/>
  </joint>
</robot>
