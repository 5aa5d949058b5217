<?xml version="1.0" encoding="utf-8"?>
<!-- "Your first hand" (docs/first-hand.md) before any annotation: the kinematics of
     first_hand.urdf and a box on each fingertip, nothing else. -->
<robot name="first_hand">
  <link name="palm"/>
  <link name="left_proximal_link"/>
  <link name="left_distal_link">
    <collision>
      <origin xyz="0 0.0175 0"/>
      <geometry><box size="0.01 0.025 0.015"/></geometry>
    </collision>
  </link>
  <link name="right_proximal_link"/>
  <link name="right_distal_link">
    <collision>
      <origin xyz="0 0.0175 0"/>
      <geometry><box size="0.01 0.025 0.015"/></geometry>
    </collision>
  </link>

  <joint name="left_proximal" type="revolute">
    <parent link="palm"/>
    <child link="left_proximal_link"/>
    <origin xyz="-0.02 0.02 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0" upper="1.6" effort="1" velocity="1"/>
  </joint>
  <joint name="left_distal" type="revolute">
    <parent link="left_proximal_link"/>
    <child link="left_distal_link"/>
    <origin xyz="0 0.05 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0" upper="1.6" effort="1" velocity="1"/>
  </joint>
  <joint name="right_proximal" type="revolute">
    <parent link="palm"/>
    <child link="right_proximal_link"/>
    <origin xyz="0.02 0.02 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.6" effort="1" velocity="1"/>
  </joint>
  <joint name="right_distal" type="revolute">
    <parent link="right_proximal_link"/>
    <child link="right_distal_link"/>
    <origin xyz="0 0.05 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.6" effort="1" velocity="1"/>
  </joint>

</robot>
