<?xml version="1.0"?>
<!-- Two-link planar arm, uniform rods (the textbook two-link arm whose M, c, g are known in closed
     form; tests/model/test_model.cpp tabulates them):
     l1 = l2 = 0.5 m, m1 = m2 = 1 kg, lc = 0.25 m, I = m l²/12 about the COM (ixx = 1e-6 instead of the ideal
     thin rod's 0 keeps the inertia positive definite; it does not enter planar motion). Both pins about +z,
     links along their local +x; gravity is −y (robot.yaml). Closed-form dynamics for tests. -->
<robot name="planar2">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="0.25 0 0" rpy="0 0 0"/><mass value="1"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="0.020833333333333332" iyz="0" izz="0.020833333333333332"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="0.25 0 0" rpy="0 0 0"/><mass value="1"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="0.020833333333333332" iyz="0" izz="0.020833333333333332"/></inertial>
  </link>
  <link name="tip"/>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="50" velocity="5"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="0.5 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="50" velocity="5"/>
  </joint>
  <joint name="tip_mount" type="fixed">
    <parent link="link2"/><child link="tip"/><origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
</robot>
