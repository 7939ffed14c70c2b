<?xml version="1.0"?>
<!--
  The planar two-finger hand of Vollhardt et al., ECC 2019, Section IV (see MODEL.md).
  World frame = palm frame. Two fingers of three revolute joints about +z, links 0.1 m.
  Finger 1 (right) base at (0.1, 0, 0), finger 2 (left) at (-0.1, 0, 0); zero angles point
  along +y, positive counter-clockwise, each joint relative to the previous link.
  The fingertips are points (no collision geometry): finger1_tip and finger2_tip.
  Visual geometry only (cylinders for links, spheres at joints and tips).
-->
<robot name="planar_two_finger">
  <material name="palm_grey"><color rgba="0.55 0.55 0.6 1"/></material>
  <material name="joint_grey"><color rgba="0.3 0.3 0.35 1"/></material>
  <material name="finger_blue"><color rgba="0.2 0.45 0.85 1"/></material>
  <material name="finger_green"><color rgba="0.2 0.7 0.4 1"/></material>
  <material name="tip_red"><color rgba="0.85 0.25 0.2 1"/></material>
  <link name="palm">
    <visual>
      <origin xyz="0 -0.01 0" rpy="0 0 0"/>
      <geometry><box size="0.24 0.02 0.02"/></geometry>
      <material name="palm_grey"/>
    </visual>
  </link>
  <joint name="finger1_joint1" type="revolute">
    <parent link="palm"/>
    <child link="finger1_link1"/>
    <origin xyz="0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="5.0" velocity="3.0"/>
  </joint>
  <link name="finger1_link1">
    <visual>
      <origin xyz="0 0.05 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.006" length="0.1"/></geometry>
      <material name="finger_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.01"/></geometry>
      <material name="joint_grey"/>
    </visual>
  </link>
  <joint name="finger1_joint2" type="revolute">
    <parent link="finger1_link1"/>
    <child link="finger1_link2"/>
    <origin xyz="0 0.1 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="5.0" velocity="3.0"/>
  </joint>
  <link name="finger1_link2">
    <visual>
      <origin xyz="0 0.05 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.006" length="0.1"/></geometry>
      <material name="finger_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.01"/></geometry>
      <material name="joint_grey"/>
    </visual>
  </link>
  <joint name="finger1_joint3" type="revolute">
    <parent link="finger1_link2"/>
    <child link="finger1_link3"/>
    <origin xyz="0 0.1 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="5.0" velocity="3.0"/>
  </joint>
  <link name="finger1_link3">
    <visual>
      <origin xyz="0 0.05 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.006" length="0.1"/></geometry>
      <material name="finger_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.01"/></geometry>
      <material name="joint_grey"/>
    </visual>
  </link>
  <joint name="finger1_tip_joint" type="fixed">
    <parent link="finger1_link3"/>
    <child link="finger1_tip"/>
    <origin xyz="0 0.1 0" rpy="0 0 0"/>
  </joint>
  <link name="finger1_tip">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="tip_red"/>
    </visual>
  </link>
  <joint name="finger2_joint1" type="revolute">
    <parent link="palm"/>
    <child link="finger2_link1"/>
    <origin xyz="-0.1 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="5.0" velocity="3.0"/>
  </joint>
  <link name="finger2_link1">
    <visual>
      <origin xyz="0 0.05 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.006" length="0.1"/></geometry>
      <material name="finger_green"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.01"/></geometry>
      <material name="joint_grey"/>
    </visual>
  </link>
  <joint name="finger2_joint2" type="revolute">
    <parent link="finger2_link1"/>
    <child link="finger2_link2"/>
    <origin xyz="0 0.1 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="5.0" velocity="3.0"/>
  </joint>
  <link name="finger2_link2">
    <visual>
      <origin xyz="0 0.05 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.006" length="0.1"/></geometry>
      <material name="finger_green"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.01"/></geometry>
      <material name="joint_grey"/>
    </visual>
  </link>
  <joint name="finger2_joint3" type="revolute">
    <parent link="finger2_link2"/>
    <child link="finger2_link3"/>
    <origin xyz="0 0.1 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="5.0" velocity="3.0"/>
  </joint>
  <link name="finger2_link3">
    <visual>
      <origin xyz="0 0.05 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.006" length="0.1"/></geometry>
      <material name="finger_green"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.01"/></geometry>
      <material name="joint_grey"/>
    </visual>
  </link>
  <joint name="finger2_tip_joint" type="fixed">
    <parent link="finger2_link3"/>
    <child link="finger2_tip"/>
    <origin xyz="0 0.1 0" rpy="0 0 0"/>
  </joint>
  <link name="finger2_tip">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.008"/></geometry>
      <material name="tip_red"/>
    </visual>
  </link>
</robot>
