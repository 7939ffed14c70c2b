<?xml version="1.0"?>
<!-- One finger of four revolute joints in a chain a, b, c, d (z axes, 40 mm links):
     c mimics b and d mimics a, so the mimic joints (c, d) are declared in the opposite
     order of their leaders (b, a). Written for pingrasp's tests. -->
<robot name="mimic_out_of_order">
  <link name="palm"/>
  <link name="l_a"/><link name="l_b"/><link name="l_c"/><link name="l_d"/><link name="tip"/>
  <link name="other"/><link name="other_tip"/>
  <joint name="a" type="revolute"><parent link="palm"/><child link="l_a"/>
    <origin xyz="0.02 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="b" type="revolute"><parent link="l_a"/><child link="l_b"/>
    <origin xyz="0 0.04 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="c" type="revolute"><parent link="l_b"/><child link="l_c"/>
    <origin xyz="0 0.04 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
    <mimic joint="b" multiplier="0.5" offset="0.1"/></joint>
  <joint name="d" type="revolute"><parent link="l_c"/><child link="l_d"/>
    <origin xyz="0 0.04 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
    <mimic joint="a" multiplier="-0.8" offset="0.2"/></joint>
  <joint name="tip_fixed" type="fixed"><parent link="l_d"/><child link="tip"/><origin xyz="0 0.04 0"/></joint>
  <joint name="e" type="revolute"><parent link="palm"/><child link="other"/>
    <origin xyz="-0.02 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="other_fixed" type="fixed"><parent link="other"/><child link="other_tip"/><origin xyz="0 0.04 0"/></joint>
</robot>
