<?xml version="1.0"?>
<!-- Three-link planar arm, uniform rods: the smallest redundant arm for the task x, y (n = 3 > m = 2).
     l1 = 0.5, l2 = 0.4, l3 = 0.3 m; m1 = 1, m2 = 0.8, m3 = 0.5 kg; COM at l/2; I = m l²/12 about the COM
     (ixx = 1e-6 keeps the inertia positive definite; it does not enter planar motion). All pins about +z,
     links along their local +x; gravity is −y (robot.yaml). Closed-form dynamics for tests. -->
<robot name="planar3">
  <!-- Visual geometry (torquelab-viewer, docs/viewer.md): cylinders and spheres of the links' real
       dimensions. Drawing only: no <collision>, and the inertials and joints above are untouched. -->
  <material name="base"><color rgba="0.35 0.36 0.40 1"/></material>
  <material name="link"><color rgba="0.93 0.48 0.12 1"/></material>
  <material name="joint"><color rgba="0.80 0.80 0.82 1"/></material>
  <material name="sensor"><color rgba="0.15 0.45 0.85 1"/></material>
  <material name="tool"><color rgba="0.55 0.56 0.60 1"/></material>
  <material name="tip"><color rgba="0.85 0.10 0.10 1"/></material>
  <link name="base">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.04"/></geometry><material name="base"/></visual>
  </link>
  <link name="link1">
    <inertial><origin xyz="0.25 0 0" rpy="0 0 0"/><mass value="1"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="0.020833333333333332" iyz="0" izz="0.020833333333333332"/></inertial>
    <visual><origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.5"/></geometry><material name="link"/></visual>
  </link>
  <link name="link2">
    <inertial><origin xyz="0.2 0 0" rpy="0 0 0"/><mass value="0.8"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="0.010666666666666666" iyz="0" izz="0.010666666666666666"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.03"/></geometry><material name="joint"/></visual>
    <visual><origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.02" length="0.4"/></geometry><material name="link"/></visual>
  </link>
  <link name="link3">
    <inertial><origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="0.5"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="0.0037500000000000003" iyz="0" izz="0.0037500000000000003"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.025"/></geometry><material name="joint"/></visual>
    <visual><origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.015" length="0.3"/></geometry><material name="link"/></visual>
  </link>
  <link name="tip">
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.01"/></geometry><material name="tip"/></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="50" velocity="5"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="0.5 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="30" velocity="5"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/><origin xyz="0.4 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="20" velocity="5"/>
  </joint>
  <joint name="tip_mount" type="fixed">
    <parent link="link3"/><child link="tip"/><origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
</robot>
