<!--
  The paper's planar two-finger hand (docs/model.md, "The paper's case study") as MJCF,
  with one coupling: finger 2's last joint follows its middle joint (an MJCF joint
  equality, q(finger2_joint3) = q(finger2_joint2)), as in a tendon-coupled finger.
  World frame = palm frame. Links 0.1 m; finger 1 (right) based at (0.1, 0, 0), finger 2
  (left) at (-0.1, 0, 0); zero angles point +y, positive counter-clockwise about +z.
  Fingertips: spheres of radius 0.01 m centred at the link ends (bodies finger1_tip,
  finger2_tip). Read by pingrasp.model.mjcf through Pinocchio's MJCF parser.
-->
<mujoco model="planar_two_finger_coupled">
  <compiler angle="radian"/>
  <worldbody>
    <body name="palm">
      <geom name="palm" type="box" size="0.12 0.01 0.01" pos="0 -0.01 0" contype="0" conaffinity="0"/>
      <body name="finger1_link1" pos="0.1 0 0">
        <inertial pos="0 0.05 0" mass="0.02" diaginertia="2e-5 2e-5 2e-5"/>
        <joint name="finger1_joint1" type="hinge" axis="0 0 1" range="-2.0944 2.0944"/>
        <body name="finger1_link2" pos="0 0.1 0">
          <inertial pos="0 0.05 0" mass="0.02" diaginertia="2e-5 2e-5 2e-5"/>
          <joint name="finger1_joint2" type="hinge" axis="0 0 1" range="-2.0944 2.0944"/>
          <body name="finger1_link3" pos="0 0.1 0">
            <inertial pos="0 0.05 0" mass="0.02" diaginertia="2e-5 2e-5 2e-5"/>
            <joint name="finger1_joint3" type="hinge" axis="0 0 1" range="-2.0944 2.0944"/>
            <body name="finger1_tip" pos="0 0.1 0">
              <geom name="finger1_tip" type="sphere" size="0.01"/>
            </body>
          </body>
        </body>
      </body>
      <body name="finger2_link1" pos="-0.1 0 0">
        <inertial pos="0 0.05 0" mass="0.02" diaginertia="2e-5 2e-5 2e-5"/>
        <joint name="finger2_joint1" type="hinge" axis="0 0 1" range="-2.0944 2.0944"/>
        <body name="finger2_link2" pos="0 0.1 0">
          <inertial pos="0 0.05 0" mass="0.02" diaginertia="2e-5 2e-5 2e-5"/>
          <joint name="finger2_joint2" type="hinge" axis="0 0 1" range="-2.0944 2.0944"/>
          <body name="finger2_link3" pos="0 0.1 0">
            <inertial pos="0 0.05 0" mass="0.02" diaginertia="2e-5 2e-5 2e-5"/>
            <joint name="finger2_joint3" type="hinge" axis="0 0 1" range="-2.0944 2.0944"/>
            <body name="finger2_tip" pos="0 0.1 0">
              <geom name="finger2_tip" type="sphere" size="0.01"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <joint joint1="finger2_joint3" joint2="finger2_joint2" polycoef="0 1 0 0 0"/>
  </equality>
</mujoco>
