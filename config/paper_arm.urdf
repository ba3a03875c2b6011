<?xml version="1.0"?>
<!-- The two-link arm of JAERI-M 89-219 (Fig. 1), written by write_urdf from paper_robot.yaml. -->
<!-- m1=1.0 m2=1.0 d1=1.0 a2=1.0 g=9.80665 (gravity magnitude: not in a URDF) -->
<robot name="paper_arm">
  <link name="world"/>
  <joint name="world_to_frame0" type="fixed">
    <!-- frame 0 of (2.1): z0 points down, along gravity -->
    <parent link="world"/>
    <child link="frame0"/>
    <origin xyz="0.0 0.0 0.0" rpy="3.141592653589793 0.0 0.0"/>
  </joint>
  <link name="frame0"/>
  <joint name="joint1" type="continuous">
    <parent link="frame0"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.0 0.0 0.5" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.25" ixy="0.0" ixz="0.0" iyy="0.25" iyz="0.0" izz="0.3333333333333333"/>
    </inertial>
  </link>
  <joint name="joint2" type="continuous">
    <!-- frame 1 of (2.1) at q1 = 0: (0, 0, d1), alpha1 = -90 deg -->
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.0 0.0 1.0" rpy="-1.5707963267948966 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.5 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.08333333333333333" iyz="0.0" izz="0.08333333333333333"/>
    </inertial>
  </link>
</robot>
