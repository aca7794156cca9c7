<?xml version="1.0"?>
<!-- KUKA LBR iiwa 14 R820 with a wrist F/T sensor and a 0.5 kg tool with a spherical tip.
     Arm parameters: RobotLocomotion/drake iiwa14_no_collision.urdf (public): link masses, COMs,
     inertias and joint frames as given there. Tool: torquelab lab tool (sensor at the
     flange, tool COM 0.05 m out, tip sphere centre 0.1 m out along the flange z axis). -->
<robot name="iiwa14">
  <!-- Visual geometry (torquelab-viewer, docs/viewer.md): cylinders and spheres of the links' real
       dimensions. Drawing only: no <collision>, and the inertials and joints above are untouched. -->
  <material name="base"><color rgba="0.35 0.36 0.40 1"/></material>
  <material name="link"><color rgba="0.93 0.48 0.12 1"/></material>
  <material name="joint"><color rgba="0.80 0.80 0.82 1"/></material>
  <material name="sensor"><color rgba="0.15 0.45 0.85 1"/></material>
  <material name="tool"><color rgba="0.55 0.56 0.60 1"/></material>
  <material name="tip"><color rgba="0.85 0.10 0.10 1"/></material>
  <link name="iiwa_link_0">
    <inertial><origin xyz="-0.1 0 0.07" rpy="0 0 0"/><mass value="5"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.03"/></inertial>
    <visual><origin xyz="0 0 0.07875" rpy="0 0 0"/><geometry><cylinder radius="0.1" length="0.1575"/></geometry><material name="base"/></visual>
  </link>
  <link name="iiwa_link_1">
    <inertial><origin xyz="0 -0.03 0.12" rpy="0 0 0"/><mass value="5.76"/>
      <inertia ixx="0.033" ixy="0" ixz="0" iyy="0.0333" iyz="0" izz="0.0123"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.07"/></geometry><material name="joint"/></visual>
    <visual><origin xyz="0 0 0.10125" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.2025"/></geometry><material name="link"/></visual>
  </link>
  <link name="iiwa_link_2">
    <inertial><origin xyz="0.0003 0.059 0.042" rpy="0 0 0"/><mass value="6.35"/>
      <inertia ixx="0.0305" ixy="0" ixz="0" iyy="0.0304" iyz="0" izz="0.011"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.07"/></geometry><material name="joint"/></visual>
    <visual><origin xyz="0 0.10225 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.065" length="0.2045"/></geometry><material name="link"/></visual>
  </link>
  <link name="iiwa_link_3">
    <inertial><origin xyz="0 0.03 0.13" rpy="0 0 0"/><mass value="3.5"/>
      <inertia ixx="0.025" ixy="0" ixz="0" iyy="0.0238" iyz="0" izz="0.0076"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.065"/></geometry><material name="joint"/></visual>
    <visual><origin xyz="0 0 0.10775" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.2155"/></geometry><material name="link"/></visual>
  </link>
  <link name="iiwa_link_4">
    <inertial><origin xyz="0 0.067 0.034" rpy="0 0 0"/><mass value="3.5"/>
      <inertia ixx="0.017" ixy="0" ixz="0" iyy="0.0164" iyz="0" izz="0.006"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.065"/></geometry><material name="joint"/></visual>
    <visual><origin xyz="0 0.09225 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.06" length="0.1845"/></geometry><material name="link"/></visual>
  </link>
  <link name="iiwa_link_5">
    <inertial><origin xyz="0.0001 0.021 0.076" rpy="0 0 0"/><mass value="3.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.0087" iyz="0" izz="0.00449"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.06"/></geometry><material name="joint"/></visual>
    <visual><origin xyz="0 0 0.10775" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.2155"/></geometry><material name="link"/></visual>
  </link>
  <link name="iiwa_link_6">
    <inertial><origin xyz="0 0.0006 0.0004" rpy="0 0 0"/><mass value="1.8"/>
      <inertia ixx="0.0049" ixy="0" ixz="0" iyy="0.0047" iyz="0" izz="0.0036"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.06"/></geometry><material name="joint"/></visual>
    <visual><origin xyz="0 0.0405 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.081"/></geometry><material name="link"/></visual>
  </link>
  <link name="iiwa_link_7">
    <inertial><origin xyz="0 0 0.02" rpy="0 0 0"/><mass value="1.2"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.05"/></geometry><material name="joint"/></visual>
    <visual><origin xyz="0 0 0.0225" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.045"/></geometry><material name="link"/></visual>
  </link>
  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/><child link="iiwa_link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.96705972839" upper="2.96705972839" effort="320" velocity="1.4835298641951802"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/><child link="iiwa_link_2"/>
    <origin xyz="0 0 0.2025" rpy="1.5707963267948966 0 3.1415926535897931"/><axis xyz="0 0 1"/>
    <limit lower="-2.09439510239" upper="2.09439510239" effort="320" velocity="1.4835298641951802"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/><child link="iiwa_link_3"/>
    <origin xyz="0 0.2045 0" rpy="1.5707963267948966 0 3.1415926535897931"/><axis xyz="0 0 1"/>
    <limit lower="-2.96705972839" upper="2.96705972839" effort="176" velocity="1.7453292519943295"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/><child link="iiwa_link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.09439510239" upper="2.09439510239" effort="176" velocity="1.3089969389957472"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/><child link="iiwa_link_5"/>
    <origin xyz="0 0.1845 0" rpy="-1.5707963267948966 3.1415926535897931 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.96705972839" upper="2.96705972839" effort="110" velocity="2.2689280275926285"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/><child link="iiwa_link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.09439510239" upper="2.09439510239" effort="40" velocity="2.356194490192345"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/><child link="iiwa_link_7"/>
    <origin xyz="0 0.081 0" rpy="-1.5707963267948966 3.1415926535897931 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.05432619099" upper="3.05432619099" effort="40" velocity="2.356194490192345"/>
    <dynamics damping="0.5"/>
  </joint>
  <!-- flange: link 7 z axis, 0.045 m out; the F/T sensor frame is the flange frame -->
  <link name="ft_sensor">
    <visual><origin xyz="0 0 -0.01" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.02"/></geometry><material name="sensor"/></visual>
  </link>
  <joint name="ft_sensor_mount" type="fixed">
    <parent link="iiwa_link_7"/><child link="ft_sensor"/><origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <link name="tool">
    <inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0002"/></inertial>
    <visual><origin xyz="0 0 0.045" rpy="0 0 0"/><geometry><cylinder radius="0.015" length="0.09"/></geometry><material name="tool"/></visual>
  </link>
  <joint name="tool_mount" type="fixed">
    <parent link="ft_sensor"/><child link="tool"/><origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool_tip">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.01"/></geometry><material name="tip"/></visual>
  </link>
  <joint name="tool_tip_mount" type="fixed">
    <parent link="tool"/><child link="tool_tip"/><origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
</robot>
