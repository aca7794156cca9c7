<?xml version="1.0"?>
<!-- Three-link planar arm, uniform rods: the smallest redundant arm for the task x, y (n = 3 > m = 2).
     l1 = 0.5, l2 = 0.4, l3 = 0.3 m; m1 = 1, m2 = 0.8, m3 = 0.5 kg; COM at l/2; I = m l²/12 about the COM
     (ixx = 1e-6 keeps the inertia positive definite; it does not enter planar motion). All pins about +z,
     links along their local +x; gravity is −y (robot.yaml). Closed-form dynamics for tests. -->
<robot name="planar3">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="0.25 0 0" rpy="0 0 0"/><mass value="1"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="0.020833333333333332" iyz="0" izz="0.020833333333333332"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="0.2 0 0" rpy="0 0 0"/><mass value="0.8"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="0.010666666666666666" iyz="0" izz="0.010666666666666666"/></inertial>
  </link>
  <link name="link3">
    <inertial><origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="0.5"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="0.0037500000000000003" iyz="0" izz="0.0037500000000000003"/></inertial>
  </link>
  <link name="tip"/>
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
