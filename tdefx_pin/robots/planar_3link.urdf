<?xml version='1.0' encoding='ASCII'?>
<robot name="planar_3link">
  <link name="base_link">
    <visual>
      <geometry>
        <box size="0.16 0.16 0.1"/>
      </geometry>
      <origin xyz="0.0 0.0 -0.05" rpy="0.0 0.0 0.0"/>
      <material name="grey">
        <color rgba="0.6 0.6 0.65 1.0"/>
      </material>
    </visual>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.25 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0009" ixy="0.0" ixz="0.0" iyy="0.04211666666666666" iyz="0.0" izz="0.04211666666666666"/>
    </inertial>
    <visual>
      <geometry>
        <cylinder radius="0.03" length="0.5"/>
      </geometry>
      <origin xyz="0.25 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="blue">
        <color rgba="0.2 0.45 0.85 1.0"/>
      </material>
    </visual>
    <visual>
      <geometry>
        <sphere radius="0.048"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <material name="orange">
        <color rgba="0.95 0.55 0.15 1.0"/>
      </material>
    </visual>
    <collision name="link1_collision">
      <geometry>
        <cylinder radius="0.03" length="0.5"/>
      </geometry>
      <origin xyz="0.25 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </collision>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.2125 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="1.4"/>
      <inertia ixx="0.0005102999999999999" ixy="0.0" ixz="0.0" iyy="0.021328066666666663" iyz="0.0" izz="0.021328066666666663"/>
    </inertial>
    <visual>
      <geometry>
        <cylinder radius="0.027" length="0.425"/>
      </geometry>
      <origin xyz="0.2125 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="blue">
        <color rgba="0.2 0.45 0.85 1.0"/>
      </material>
    </visual>
    <visual>
      <geometry>
        <sphere radius="0.0432"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <material name="orange">
        <color rgba="0.95 0.55 0.15 1.0"/>
      </material>
    </visual>
    <collision name="link2_collision">
      <geometry>
        <cylinder radius="0.027" length="0.425"/>
      </geometry>
      <origin xyz="0.2125 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </collision>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.18062499999999998 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.9799999999999999"/>
      <inertia ixx="0.00028934010000000005" ixy="0.0" ixz="0.0" iyy="0.010802297654166662" iyz="0.0" izz="0.010802297654166662"/>
    </inertial>
    <visual>
      <geometry>
        <cylinder radius="0.024300000000000002" length="0.36124999999999996"/>
      </geometry>
      <origin xyz="0.18062499999999998 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
      <material name="blue">
        <color rgba="0.2 0.45 0.85 1.0"/>
      </material>
    </visual>
    <visual>
      <geometry>
        <sphere radius="0.038880000000000005"/>
      </geometry>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <material name="orange">
        <color rgba="0.95 0.55 0.15 1.0"/>
      </material>
    </visual>
    <collision name="link3_collision">
      <geometry>
        <cylinder radius="0.024300000000000002" length="0.36124999999999996"/>
      </geometry>
      <origin xyz="0.18062499999999998 0.0 0.0" rpy="-0.0 1.5707963267948966 0.0"/>
    </collision>
  </link>
  <link name="tip"/>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit effort="200.0" velocity="10.0" lower="-3.0" upper="3.0"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.5 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit effort="120.0" velocity="10.0" lower="-3.0" upper="3.0"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.425 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit effort="72.0" velocity="10.0" lower="-3.0" upper="3.0"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="link3"/>
    <child link="tip"/>
    <origin xyz="0.36124999999999996 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <material name="blue">
    <color rgba="0.2 0.45 0.85 1.0"/>
  </material>
  <material name="orange">
    <color rgba="0.95 0.55 0.15 1.0"/>
  </material>
  <material name="grey">
    <color rgba="0.6 0.6 0.65 1.0"/>
  </material>
</robot>
