<?xml version="1.0" encoding="utf-8"?>
<!-- "Your first hand": a planar two-finger, one-tendon hand written straight from
     docs/hand-format.md, as a new user would. Proximal joints 40 mm apart, 50 mm proximal
     links, 40/20 mN*m/rad springs, 8/4 mm pulleys, 25 mm flat pads; a 20 mm cylinder between
     the pads. The left finger flexes toward +x (axis -z), the right one toward -x (axis +z). -->
<robot name="first_hand" xmlns:underact="urn:underact:hand:1">
  <link name="palm"/>
  <link name="left_proximal_link"/>
  <link name="left_distal_link"/>
  <link name="right_proximal_link"/>
  <link name="right_distal_link"/>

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

  <underact:hand motion="planar" object_xyz="0 87.5mm 0"/>
  <underact:spring joint="left_proximal" stiffness="40mN*m/rad"/>
  <underact:spring joint="left_distal" stiffness="20mN*m/rad"/>
  <underact:spring joint="right_proximal" stiffness="40mN*m/rad"/>
  <underact:spring joint="right_distal" stiffness="20mN*m/rad"/>
  <underact:tendon name="flexor">
    <underact:pulley joint="left_proximal" radius="8mm"/>
    <underact:pulley joint="left_distal" radius="4mm"/>
    <underact:pulley joint="right_proximal" radius="8mm"/>
    <underact:pulley joint="right_distal" radius="4mm"/>
  </underact:tendon>
  <underact:pad name="left_tip" link="left_distal_link" shape="flat" xyz="5mm 5mm 0"
                normal="1 0 0" tangent="0 1 0" length="25mm" width="15mm"/>
  <underact:pad name="right_tip" link="right_distal_link" shape="flat" xyz="-5mm 5mm 0"
                normal="-1 0 0" tangent="0 1 0" length="25mm" width="15mm"/>
</robot>
