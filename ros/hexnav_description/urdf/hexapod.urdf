<?xml version="1.0"?>
<!-- hexnav's physics hexapod; generated from hexnav_physics::robot::RobotSpec (do not edit by hand). -->
<robot name="hexnav_hexapod">
  <link name="base_link">
    <visual>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0.000000 0"/>
      <geometry><box size="0.4400 0.2600 0.0800"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0.000000 0"/>
      <geometry><box size="0.4400 0.2600 0.0800"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.0000 0.0000 0.0000"/>
      <mass value="6.0000"/>
      <inertia ixx="0.037000" ixy="0" ixz="0" iyy="0.100000" iyz="0" izz="0.130600"/>
    </inertial>
  </link>
  <link name="fl_coxa_link">
    <visual>
      <origin xyz="0.0250 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0200" length="0.0500"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0250 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0200" length="0.0500"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.0250 0.0000 0.0000"/>
      <mass value="0.1500"/>
      <inertia ixx="0.000040" ixy="0" ixz="0" iyy="0.000051" iyz="0" izz="0.000051"/>
    </inertial>
  </link>
  <joint name="fl_coxa_joint" type="revolute">
    <parent link="base_link"/>
    <child link="fl_coxa_link"/>
    <origin xyz="0.2000 0.1300 0.0000" rpy="0 0 0.785398"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9000" upper="0.9000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="fl_femur_link">
    <visual>
      <origin xyz="0.1400 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0180" length="0.2800"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.1400 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0180" length="0.2800"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.1400 0.0000 0.0000"/>
      <mass value="0.3000"/>
      <inertia ixx="0.000065" ixy="0" ixz="0" iyy="0.001992" iyz="0" izz="0.001992"/>
    </inertial>
  </link>
  <joint name="fl_femur_joint" type="revolute">
    <parent link="fl_coxa_link"/>
    <child link="fl_femur_link"/>
    <origin xyz="0.0500 0.0000 0.0000" rpy="0 0 0.000000"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.9000" upper="1.3000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="fl_tibia_link">
    <visual>
      <origin xyz="0.1900 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0140" length="0.3800"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.1900 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0140" length="0.3800"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.1900 0.0000 0.0000"/>
      <mass value="0.2200"/>
      <inertia ixx="0.000029" ixy="0" ixz="0" iyy="0.002662" iyz="0" izz="0.002662"/>
    </inertial>
  </link>
  <joint name="fl_tibia_joint" type="revolute">
    <parent link="fl_femur_link"/>
    <child link="fl_tibia_link"/>
    <origin xyz="0.2800 0.0000 0.0000" rpy="0 0 0.000000"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.2000" upper="2.9000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="fl_foot_link">
    <visual>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0.000000 0"/>
      <geometry><sphere radius="0.0200"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0.000000 0"/>
      <geometry><sphere radius="0.0200"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.0000 0.0000 0.0000"/>
      <mass value="0.0300"/>
      <inertia ixx="0.000008" ixy="0" ixz="0" iyy="0.000008" iyz="0" izz="0.000008"/>
    </inertial>
  </link>
  <joint name="fl_foot_joint" type="fixed">
    <parent link="fl_tibia_link"/>
    <child link="fl_foot_link"/>
    <origin xyz="0.3800 0.0000 0.0000" rpy="0 0 0.000000"/>
  </joint>
  <link name="ml_coxa_link">
    <visual>
      <origin xyz="0.0250 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0200" length="0.0500"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0250 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0200" length="0.0500"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.0250 0.0000 0.0000"/>
      <mass value="0.1500"/>
      <inertia ixx="0.000040" ixy="0" ixz="0" iyy="0.000051" iyz="0" izz="0.000051"/>
    </inertial>
  </link>
  <joint name="ml_coxa_joint" type="revolute">
    <parent link="base_link"/>
    <child link="ml_coxa_link"/>
    <origin xyz="0.0000 0.1300 0.0000" rpy="0 0 1.570796"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9000" upper="0.9000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="ml_femur_link">
    <visual>
      <origin xyz="0.1400 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0180" length="0.2800"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.1400 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0180" length="0.2800"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.1400 0.0000 0.0000"/>
      <mass value="0.3000"/>
      <inertia ixx="0.000065" ixy="0" ixz="0" iyy="0.001992" iyz="0" izz="0.001992"/>
    </inertial>
  </link>
  <joint name="ml_femur_joint" type="revolute">
    <parent link="ml_coxa_link"/>
    <child link="ml_femur_link"/>
    <origin xyz="0.0500 0.0000 0.0000" rpy="0 0 0.000000"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.9000" upper="1.3000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="ml_tibia_link">
    <visual>
      <origin xyz="0.1900 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0140" length="0.3800"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.1900 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0140" length="0.3800"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.1900 0.0000 0.0000"/>
      <mass value="0.2200"/>
      <inertia ixx="0.000029" ixy="0" ixz="0" iyy="0.002662" iyz="0" izz="0.002662"/>
    </inertial>
  </link>
  <joint name="ml_tibia_joint" type="revolute">
    <parent link="ml_femur_link"/>
    <child link="ml_tibia_link"/>
    <origin xyz="0.2800 0.0000 0.0000" rpy="0 0 0.000000"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.2000" upper="2.9000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="ml_foot_link">
    <visual>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0.000000 0"/>
      <geometry><sphere radius="0.0200"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0.000000 0"/>
      <geometry><sphere radius="0.0200"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.0000 0.0000 0.0000"/>
      <mass value="0.0300"/>
      <inertia ixx="0.000008" ixy="0" ixz="0" iyy="0.000008" iyz="0" izz="0.000008"/>
    </inertial>
  </link>
  <joint name="ml_foot_joint" type="fixed">
    <parent link="ml_tibia_link"/>
    <child link="ml_foot_link"/>
    <origin xyz="0.3800 0.0000 0.0000" rpy="0 0 0.000000"/>
  </joint>
  <link name="rl_coxa_link">
    <visual>
      <origin xyz="0.0250 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0200" length="0.0500"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0250 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0200" length="0.0500"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.0250 0.0000 0.0000"/>
      <mass value="0.1500"/>
      <inertia ixx="0.000040" ixy="0" ixz="0" iyy="0.000051" iyz="0" izz="0.000051"/>
    </inertial>
  </link>
  <joint name="rl_coxa_joint" type="revolute">
    <parent link="base_link"/>
    <child link="rl_coxa_link"/>
    <origin xyz="-0.2000 0.1300 0.0000" rpy="0 0 2.356194"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9000" upper="0.9000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="rl_femur_link">
    <visual>
      <origin xyz="0.1400 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0180" length="0.2800"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.1400 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0180" length="0.2800"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.1400 0.0000 0.0000"/>
      <mass value="0.3000"/>
      <inertia ixx="0.000065" ixy="0" ixz="0" iyy="0.001992" iyz="0" izz="0.001992"/>
    </inertial>
  </link>
  <joint name="rl_femur_joint" type="revolute">
    <parent link="rl_coxa_link"/>
    <child link="rl_femur_link"/>
    <origin xyz="0.0500 0.0000 0.0000" rpy="0 0 0.000000"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.9000" upper="1.3000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="rl_tibia_link">
    <visual>
      <origin xyz="0.1900 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0140" length="0.3800"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.1900 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0140" length="0.3800"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.1900 0.0000 0.0000"/>
      <mass value="0.2200"/>
      <inertia ixx="0.000029" ixy="0" ixz="0" iyy="0.002662" iyz="0" izz="0.002662"/>
    </inertial>
  </link>
  <joint name="rl_tibia_joint" type="revolute">
    <parent link="rl_femur_link"/>
    <child link="rl_tibia_link"/>
    <origin xyz="0.2800 0.0000 0.0000" rpy="0 0 0.000000"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.2000" upper="2.9000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="rl_foot_link">
    <visual>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0.000000 0"/>
      <geometry><sphere radius="0.0200"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0.000000 0"/>
      <geometry><sphere radius="0.0200"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.0000 0.0000 0.0000"/>
      <mass value="0.0300"/>
      <inertia ixx="0.000008" ixy="0" ixz="0" iyy="0.000008" iyz="0" izz="0.000008"/>
    </inertial>
  </link>
  <joint name="rl_foot_joint" type="fixed">
    <parent link="rl_tibia_link"/>
    <child link="rl_foot_link"/>
    <origin xyz="0.3800 0.0000 0.0000" rpy="0 0 0.000000"/>
  </joint>
  <link name="fr_coxa_link">
    <visual>
      <origin xyz="0.0250 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0200" length="0.0500"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0250 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0200" length="0.0500"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.0250 0.0000 0.0000"/>
      <mass value="0.1500"/>
      <inertia ixx="0.000040" ixy="0" ixz="0" iyy="0.000051" iyz="0" izz="0.000051"/>
    </inertial>
  </link>
  <joint name="fr_coxa_joint" type="revolute">
    <parent link="base_link"/>
    <child link="fr_coxa_link"/>
    <origin xyz="0.2000 -0.1300 0.0000" rpy="0 0 -0.785398"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9000" upper="0.9000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="fr_femur_link">
    <visual>
      <origin xyz="0.1400 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0180" length="0.2800"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.1400 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0180" length="0.2800"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.1400 0.0000 0.0000"/>
      <mass value="0.3000"/>
      <inertia ixx="0.000065" ixy="0" ixz="0" iyy="0.001992" iyz="0" izz="0.001992"/>
    </inertial>
  </link>
  <joint name="fr_femur_joint" type="revolute">
    <parent link="fr_coxa_link"/>
    <child link="fr_femur_link"/>
    <origin xyz="0.0500 0.0000 0.0000" rpy="0 0 0.000000"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.9000" upper="1.3000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="fr_tibia_link">
    <visual>
      <origin xyz="0.1900 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0140" length="0.3800"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.1900 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0140" length="0.3800"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.1900 0.0000 0.0000"/>
      <mass value="0.2200"/>
      <inertia ixx="0.000029" ixy="0" ixz="0" iyy="0.002662" iyz="0" izz="0.002662"/>
    </inertial>
  </link>
  <joint name="fr_tibia_joint" type="revolute">
    <parent link="fr_femur_link"/>
    <child link="fr_tibia_link"/>
    <origin xyz="0.2800 0.0000 0.0000" rpy="0 0 0.000000"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.2000" upper="2.9000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="fr_foot_link">
    <visual>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0.000000 0"/>
      <geometry><sphere radius="0.0200"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0.000000 0"/>
      <geometry><sphere radius="0.0200"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.0000 0.0000 0.0000"/>
      <mass value="0.0300"/>
      <inertia ixx="0.000008" ixy="0" ixz="0" iyy="0.000008" iyz="0" izz="0.000008"/>
    </inertial>
  </link>
  <joint name="fr_foot_joint" type="fixed">
    <parent link="fr_tibia_link"/>
    <child link="fr_foot_link"/>
    <origin xyz="0.3800 0.0000 0.0000" rpy="0 0 0.000000"/>
  </joint>
  <link name="mr_coxa_link">
    <visual>
      <origin xyz="0.0250 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0200" length="0.0500"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0250 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0200" length="0.0500"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.0250 0.0000 0.0000"/>
      <mass value="0.1500"/>
      <inertia ixx="0.000040" ixy="0" ixz="0" iyy="0.000051" iyz="0" izz="0.000051"/>
    </inertial>
  </link>
  <joint name="mr_coxa_joint" type="revolute">
    <parent link="base_link"/>
    <child link="mr_coxa_link"/>
    <origin xyz="0.0000 -0.1300 0.0000" rpy="0 0 -1.570796"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9000" upper="0.9000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="mr_femur_link">
    <visual>
      <origin xyz="0.1400 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0180" length="0.2800"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.1400 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0180" length="0.2800"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.1400 0.0000 0.0000"/>
      <mass value="0.3000"/>
      <inertia ixx="0.000065" ixy="0" ixz="0" iyy="0.001992" iyz="0" izz="0.001992"/>
    </inertial>
  </link>
  <joint name="mr_femur_joint" type="revolute">
    <parent link="mr_coxa_link"/>
    <child link="mr_femur_link"/>
    <origin xyz="0.0500 0.0000 0.0000" rpy="0 0 0.000000"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.9000" upper="1.3000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="mr_tibia_link">
    <visual>
      <origin xyz="0.1900 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0140" length="0.3800"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.1900 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0140" length="0.3800"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.1900 0.0000 0.0000"/>
      <mass value="0.2200"/>
      <inertia ixx="0.000029" ixy="0" ixz="0" iyy="0.002662" iyz="0" izz="0.002662"/>
    </inertial>
  </link>
  <joint name="mr_tibia_joint" type="revolute">
    <parent link="mr_femur_link"/>
    <child link="mr_tibia_link"/>
    <origin xyz="0.2800 0.0000 0.0000" rpy="0 0 0.000000"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.2000" upper="2.9000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="mr_foot_link">
    <visual>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0.000000 0"/>
      <geometry><sphere radius="0.0200"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0.000000 0"/>
      <geometry><sphere radius="0.0200"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.0000 0.0000 0.0000"/>
      <mass value="0.0300"/>
      <inertia ixx="0.000008" ixy="0" ixz="0" iyy="0.000008" iyz="0" izz="0.000008"/>
    </inertial>
  </link>
  <joint name="mr_foot_joint" type="fixed">
    <parent link="mr_tibia_link"/>
    <child link="mr_foot_link"/>
    <origin xyz="0.3800 0.0000 0.0000" rpy="0 0 0.000000"/>
  </joint>
  <link name="rr_coxa_link">
    <visual>
      <origin xyz="0.0250 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0200" length="0.0500"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0250 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0200" length="0.0500"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.0250 0.0000 0.0000"/>
      <mass value="0.1500"/>
      <inertia ixx="0.000040" ixy="0" ixz="0" iyy="0.000051" iyz="0" izz="0.000051"/>
    </inertial>
  </link>
  <joint name="rr_coxa_joint" type="revolute">
    <parent link="base_link"/>
    <child link="rr_coxa_link"/>
    <origin xyz="-0.2000 -0.1300 0.0000" rpy="0 0 -2.356194"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.9000" upper="0.9000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="rr_femur_link">
    <visual>
      <origin xyz="0.1400 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0180" length="0.2800"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.1400 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0180" length="0.2800"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.1400 0.0000 0.0000"/>
      <mass value="0.3000"/>
      <inertia ixx="0.000065" ixy="0" ixz="0" iyy="0.001992" iyz="0" izz="0.001992"/>
    </inertial>
  </link>
  <joint name="rr_femur_joint" type="revolute">
    <parent link="rr_coxa_link"/>
    <child link="rr_femur_link"/>
    <origin xyz="0.0500 0.0000 0.0000" rpy="0 0 0.000000"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.9000" upper="1.3000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="rr_tibia_link">
    <visual>
      <origin xyz="0.1900 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0140" length="0.3800"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.1900 0.0000 0.0000" rpy="0 1.570796 0"/>
      <geometry><cylinder radius="0.0140" length="0.3800"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.1900 0.0000 0.0000"/>
      <mass value="0.2200"/>
      <inertia ixx="0.000029" ixy="0" ixz="0" iyy="0.002662" iyz="0" izz="0.002662"/>
    </inertial>
  </link>
  <joint name="rr_tibia_joint" type="revolute">
    <parent link="rr_femur_link"/>
    <child link="rr_tibia_link"/>
    <origin xyz="0.2800 0.0000 0.0000" rpy="0 0 0.000000"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.2000" upper="2.9000" effort="50.0" velocity="8.0"/>
  </joint>
  <link name="rr_foot_link">
    <visual>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0.000000 0"/>
      <geometry><sphere radius="0.0200"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0000 0.0000 0.0000" rpy="0 0.000000 0"/>
      <geometry><sphere radius="0.0200"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.0000 0.0000 0.0000"/>
      <mass value="0.0300"/>
      <inertia ixx="0.000008" ixy="0" ixz="0" iyy="0.000008" iyz="0" izz="0.000008"/>
    </inertial>
  </link>
  <joint name="rr_foot_joint" type="fixed">
    <parent link="rr_tibia_link"/>
    <child link="rr_foot_link"/>
    <origin xyz="0.3800 0.0000 0.0000" rpy="0 0 0.000000"/>
  </joint>
</robot>
