<?xml version="1.0"?>
<!--
  Strata: "mimic6", a synthetic test robot for mimic joints (written for Strata, no
  third-party content). Six moving joints, three of which mimic another, so q has three
  coordinates (j1, j2, j4):
  - j3 follows j2 on the same chain (q3 = -0.7 q2 + 0.2): a coordinate whose two joints
    support the same link;
  - j6 follows j2 from another branch (q6 = 0.5 q2), below the independent j4;
  - j5 (prismatic) follows j4 (prismatic) on a sibling branch (q5 = 1.5 q4 + 0.01).
  Depth-first, the bodies are j1 j2 j3 j4 j6 j5: body indices and coordinates of q differ
  after j3. Axes are unaligned; inertia tensors have products of inertia.
-->
<robot name="mimic6">
  <link name="base"/>

  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="100" velocity="5"/>
  </joint>
  <link name="l1">
    <inertial>
      <origin xyz="0.02 0 0.1" rpy="0.1 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.03" ixy="0.001" ixz="0" iyy="0.025" iyz="0.002" izz="0.02"/>
    </inertial>
  </link>

  <joint name="j2" type="revolute">
    <parent link="l1"/>
    <child link="l2"/>
    <origin xyz="0 0.05 0.2" rpy="0.3 0 0"/>
    <axis xyz="0 1 0.2"/>
    <limit lower="-2" upper="2" effort="50" velocity="5"/>
  </joint>
  <link name="l2">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0.2 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.004" ixy="0.0002" ixz="0.0001" iyy="0.01" iyz="0" izz="0.011"/>
    </inertial>
  </link>

  <joint name="j3" type="revolute">
    <parent link="l2"/>
    <child link="l3"/>
    <origin xyz="0.3 0 0" rpy="0 0 0.4"/>
    <axis xyz="0.3 1 0"/>
    <limit lower="-2" upper="2" effort="50" velocity="5"/>
    <mimic joint="j2" multiplier="-0.7" offset="0.2"/>
  </joint>
  <link name="l3">
    <inertial>
      <origin xyz="0.1 0.01 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.002" ixy="0" ixz="0.0003" iyy="0.006" iyz="0" izz="0.006"/>
    </inertial>
  </link>
  <joint name="tip3_joint" type="fixed">
    <parent link="l3"/>
    <child link="tip3"/>
    <origin xyz="0.2 0 0" rpy="0 0.5 0"/>
  </joint>
  <link name="tip3"/>

  <joint name="j4" type="prismatic">
    <parent link="l1"/>
    <child link="l4"/>
    <origin xyz="0 -0.1 0.15" rpy="0 0 -0.3"/>
    <axis xyz="1 0 0.1"/>
    <limit lower="-0.2" upper="0.2" effort="50" velocity="1"/>
  </joint>
  <link name="l4">
    <inertial>
      <origin xyz="0 -0.05 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0008" iyz="0.0001" izz="0.0012"/>
    </inertial>
  </link>

  <joint name="j6" type="revolute">
    <parent link="l4"/>
    <child link="l6"/>
    <origin xyz="0 -0.1 0" rpy="0.2 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="5"/>
    <mimic joint="j2" multiplier="0.5"/>
  </joint>
  <link name="l6">
    <inertial>
      <origin xyz="0 -0.08 0.02"/>
      <mass value="0.4"/>
      <inertia ixx="0.0009" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0009"/>
    </inertial>
  </link>

  <joint name="j5" type="prismatic">
    <parent link="l1"/>
    <child link="l5"/>
    <origin xyz="0 0.1 0.15" rpy="0 0 0.3"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="0.3" effort="50" velocity="1"/>
    <mimic joint="j4" multiplier="1.5" offset="0.01"/>
  </joint>
  <link name="l5">
    <inertial>
      <origin xyz="0.02 0.04 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0007" ixy="0.0001" ixz="0" iyy="0.0009" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="tip5_joint" type="fixed">
    <parent link="l5"/>
    <child link="tip5"/>
    <origin xyz="0 0.08 0"/>
  </joint>
  <link name="tip5"/>
</robot>
