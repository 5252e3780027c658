<?xml version="1.0"?>
<!--
  Strata: "upper_body17", a 17-DOF humanoid upper body (torso 3 + two 7-DOF arms) for the
  simulation of the paper's experiment (paper section V-B).
  Written for Strata from simple geometric approximations; no third-party content.
  Its sizes and masses are of the class of DLR's Rollin' Justin upper body with arms of the
  DLR LWR III / KUKA LWR 4 class. It is APPROXIMATE and it is NOT the DLR model.
  All numbers and their origin: README.md next to this file.

  Frames: base_link at the hip (top of the mobile base, not modelled), x forward, y left,
  z up; gravity is not part of the URDF (Strata's default for URDF robots: (0, 0, -9.81)).
  Torso: torso_1 about z (vertical), torso_2 and torso_3 about y (horizontal, forward bend
  positive). Arms: LWR-like A1..A7 about z, y, z, y, z, y, z of their own frames; all arm
  frames coincide in orientation at q = 0 and the arm is then straight along its mount z
  axis, which points laterally outward and 30 deg below the horizontal.
  Inertias: solid cylinders Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2; boxes
  Ixx = m (b^2 + c^2) / 12 (cyclic); head sphere I = 2 m r^2 / 5; all about the COM.
  Joint order (Strata, depth-first, children in file order):
    torso_1 torso_2 torso_3 left_arm_1 .. left_arm_7 right_arm_1 .. right_arm_7
-->
<robot name="upper_body17">
  <!-- Fixed root: the hip, top of the mobile base (not modelled, no inertia). -->
  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.14" length="0.04"/></geometry>
    </visual>
  </link>

  <!-- ============ torso: yaw (z), pitch (y), pitch (y) ============ -->
  <joint name="torso_1" type="revolute">
    <parent link="base_link"/>
    <child link="torso_link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963" upper="1.5707963" effort="150" velocity="1.5707963"/>
  </joint>
  <link name="torso_link1">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.0110833" ixy="0" ixz="0" iyy="0.0110833" iyz="0" izz="0.018"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.1"/></geometry>
    </visual>
  </link>
  <joint name="torso_2" type="revolute">
    <parent link="torso_link1"/>
    <child link="torso_link2"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.7853982" upper="1.5707963" effort="400" velocity="1.5707963"/>
  </joint>
  <link name="torso_link2">
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="4.5"/>
      <inertia ixx="0.05535" ixy="0" ixz="0" iyy="0.04875" iyz="0" izz="0.0366"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><box size="0.2 0.24 0.3"/></geometry>
    </visual>
  </link>
  <joint name="torso_3" type="revolute">
    <parent link="torso_link2"/>
    <child link="chest"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963" upper="1.5707963" effort="400" velocity="1.5707963"/>
  </joint>
  <link name="chest">
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="5.5"/>
      <inertia ixx="0.0825" ixy="0" ixz="0" iyy="0.0634333" iyz="0" izz="0.0634333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><box size="0.22 0.3 0.3"/></geometry>
    </visual>
  </link>
  <!-- Head (neck not actuated in the 17-DOF model): fixed, merged into the chest. -->
  <joint name="head_joint" type="fixed">
    <parent link="chest"/>
    <child link="head"/>
    <origin xyz="0 0 0.42" rpy="0 0 0"/>
  </joint>
  <link name="head">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.008"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
    </visual>
  </link>

  <!-- ============ left arm: A1..A7 = z y z y z y z ============ -->
  <!-- mount: rotation about chest x by -120 deg, so that the arm's z axis points left and 30 deg down -->
  <joint name="left_arm_1" type="revolute">
    <parent link="chest"/>
    <child link="left_arm_link1"/>
    <origin xyz="0 0.1 0.3" rpy="-2.0943951 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597" upper="2.9670597" effort="176" velocity="1.9198622"/>
  </joint>
  <link name="left_arm_link1">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.0118519" ixy="0" ixz="0" iyy="0.0118519" iyz="0" izz="0.0057038"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2"/></geometry>
    </visual>
  </link>
  <joint name="left_arm_2" type="revolute">
    <parent link="left_arm_link1"/>
    <child link="left_arm_link2"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951" upper="2.0943951" effort="176" velocity="1.9198622"/>
  </joint>
  <link name="left_arm_link2">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.0118519" ixy="0" ixz="0" iyy="0.0118519" iyz="0" izz="0.0057038"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2"/></geometry>
    </visual>
  </link>
  <joint name="left_arm_3" type="revolute">
    <parent link="left_arm_link2"/>
    <child link="left_arm_link3"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597" upper="2.9670597" effort="100" velocity="2.2340214"/>
  </joint>
  <link name="left_arm_link3">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.010974" ixy="0" ixz="0" iyy="0.010974" iyz="0" izz="0.0052813"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2"/></geometry>
    </visual>
  </link>
  <joint name="left_arm_4" type="revolute">
    <parent link="left_arm_link3"/>
    <child link="left_arm_link4"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951" upper="2.0943951" effort="100" velocity="2.2340214"/>
  </joint>
  <link name="left_arm_link4">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.010974" ixy="0" ixz="0" iyy="0.010974" iyz="0" izz="0.0052813"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2"/></geometry>
    </visual>
  </link>
  <joint name="left_arm_5" type="revolute">
    <parent link="left_arm_link4"/>
    <child link="left_arm_link5"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597" upper="2.9670597" effort="100" velocity="3.5604717"/>
  </joint>
  <link name="left_arm_link5">
    <inertial>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <mass value="1.7"/>
      <inertia ixx="0.0063998" ixy="0" ixz="0" iyy="0.0063998" iyz="0" izz="0.0025713"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.19"/></geometry>
    </visual>
  </link>
  <joint name="left_arm_6" type="revolute">
    <parent link="left_arm_link5"/>
    <child link="left_arm_link6"/>
    <origin xyz="0 0 0.19" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951" upper="2.0943951" effort="38" velocity="3.2114058"/>
  </joint>
  <link name="left_arm_link6">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.0023333" ixy="0" ixz="0" iyy="0.0023333" iyz="0" izz="0.002"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
    </visual>
  </link>
  <joint name="left_arm_7" type="revolute">
    <parent link="left_arm_link6"/>
    <child link="left_arm_link7"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597" upper="2.9670597" effort="38" velocity="3.2114058"/>
  </joint>
  <link name="left_arm_link7">
    <inertial>
      <origin xyz="0 0 0.039" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0002721" ixy="0" ixz="0" iyy="0.0002721" iyz="0" izz="0.00024"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.039" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.078"/></geometry>
    </visual>
  </link>
  <!-- flange (A7 output), 0.078 m beyond the wrist centre; carries the hand mass -->
  <joint name="left_flange_joint" type="fixed">
    <parent link="left_arm_link7"/>
    <child link="left_flange"/>
    <origin xyz="0 0 0.078" rpy="0 0 0"/>
  </joint>
  <link name="left_flange">
    <inertial>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0027375" ixy="0" ixz="0" iyy="0.0027375" iyz="0" izz="0.001875"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
    </visual>
  </link>
  <!-- hand frame (TCP), 0.10 m beyond the flange, same orientation -->
  <joint name="left_hand_joint" type="fixed">
    <parent link="left_flange"/>
    <child link="left_hand"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="left_hand">
  </link>

  <!-- ============ right arm: A1..A7 = z y z y z y z ============ -->
  <!-- mount: rotation about chest x by 120 deg, so that the arm's z axis points right and 30 deg down -->
  <joint name="right_arm_1" type="revolute">
    <parent link="chest"/>
    <child link="right_arm_link1"/>
    <origin xyz="0 -0.1 0.3" rpy="2.0943951 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597" upper="2.9670597" effort="176" velocity="1.9198622"/>
  </joint>
  <link name="right_arm_link1">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.0118519" ixy="0" ixz="0" iyy="0.0118519" iyz="0" izz="0.0057038"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2"/></geometry>
    </visual>
  </link>
  <joint name="right_arm_2" type="revolute">
    <parent link="right_arm_link1"/>
    <child link="right_arm_link2"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951" upper="2.0943951" effort="176" velocity="1.9198622"/>
  </joint>
  <link name="right_arm_link2">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.0118519" ixy="0" ixz="0" iyy="0.0118519" iyz="0" izz="0.0057038"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2"/></geometry>
    </visual>
  </link>
  <joint name="right_arm_3" type="revolute">
    <parent link="right_arm_link2"/>
    <child link="right_arm_link3"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597" upper="2.9670597" effort="100" velocity="2.2340214"/>
  </joint>
  <link name="right_arm_link3">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.010974" ixy="0" ixz="0" iyy="0.010974" iyz="0" izz="0.0052813"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2"/></geometry>
    </visual>
  </link>
  <joint name="right_arm_4" type="revolute">
    <parent link="right_arm_link3"/>
    <child link="right_arm_link4"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951" upper="2.0943951" effort="100" velocity="2.2340214"/>
  </joint>
  <link name="right_arm_link4">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.010974" ixy="0" ixz="0" iyy="0.010974" iyz="0" izz="0.0052813"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2"/></geometry>
    </visual>
  </link>
  <joint name="right_arm_5" type="revolute">
    <parent link="right_arm_link4"/>
    <child link="right_arm_link5"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597" upper="2.9670597" effort="100" velocity="3.5604717"/>
  </joint>
  <link name="right_arm_link5">
    <inertial>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <mass value="1.7"/>
      <inertia ixx="0.0063998" ixy="0" ixz="0" iyy="0.0063998" iyz="0" izz="0.0025713"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.19"/></geometry>
    </visual>
  </link>
  <joint name="right_arm_6" type="revolute">
    <parent link="right_arm_link5"/>
    <child link="right_arm_link6"/>
    <origin xyz="0 0 0.19" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951" upper="2.0943951" effort="38" velocity="3.2114058"/>
  </joint>
  <link name="right_arm_link6">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.0023333" ixy="0" ixz="0" iyy="0.0023333" iyz="0" izz="0.002"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
    </visual>
  </link>
  <joint name="right_arm_7" type="revolute">
    <parent link="right_arm_link6"/>
    <child link="right_arm_link7"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597" upper="2.9670597" effort="38" velocity="3.2114058"/>
  </joint>
  <link name="right_arm_link7">
    <inertial>
      <origin xyz="0 0 0.039" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0002721" ixy="0" ixz="0" iyy="0.0002721" iyz="0" izz="0.00024"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.039" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.078"/></geometry>
    </visual>
  </link>
  <!-- flange (A7 output), 0.078 m beyond the wrist centre; carries the hand mass -->
  <joint name="right_flange_joint" type="fixed">
    <parent link="right_arm_link7"/>
    <child link="right_flange"/>
    <origin xyz="0 0 0.078" rpy="0 0 0"/>
  </joint>
  <link name="right_flange">
    <inertial>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0027375" ixy="0" ixz="0" iyy="0.0027375" iyz="0" izz="0.001875"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
    </visual>
  </link>
  <!-- hand frame (TCP), 0.10 m beyond the flange, same orientation -->
  <joint name="right_hand_joint" type="fixed">
    <parent link="right_flange"/>
    <child link="right_hand"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="right_hand">
  </link>
</robot>
