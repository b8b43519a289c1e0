<?xml version="1.0"?>
<!-- The 2-DOF arm of the TDEFxFSMC paper (docs/theory.md §1).
     Planar arm in the vertical x-z plane, gravity along -z. q = 0 is horizontal (links along +x);
     positive q lifts the arm (joint axes along -y). l1 = l2 = 1 m, point masses m1 = m2 = 0.15 kg
     at the link tips, zero link inertia tensors. The paper's I1 = I2 = 0.5 kg m^2 enter only the
     diagonal of M, so they are rotor armature: they live in two_link.toml, not here. -->
<robot name="two_link">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="blue"><color rgba="0.2 0.45 0.85 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.15 1"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 -0.05"/>
      <geometry><box size="0.16 0.16 0.1"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="5000" velocity="100"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="1 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="1.0"/></geometry>
      <material name="blue"/>
    </visual>
    <visual>
      <origin xyz="1 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="orange"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="5000" velocity="100"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="1 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.02" length="1.0"/></geometry>
      <material name="blue"/>
    </visual>
    <visual>
      <origin xyz="1 0 0"/>
      <geometry><sphere radius="0.05"/></geometry>
      <material name="orange"/>
    </visual>
  </link>

  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="1 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
