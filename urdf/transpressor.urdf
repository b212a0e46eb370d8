<?xml version="1.0"?>
<robot name="transpressor">
  <material name="link"><color rgba="0.62 0.64 0.68 1.0"/></material>
  <material name="base"><color rgba="0.25 0.25 0.28 1.0"/></material>
  <material name="axis1"><color rgba="0.85 0.2 0.2 1.0"/></material>
  <material name="axis2"><color rgba="0.2 0.7 0.25 1.0"/></material>
  <material name="axis3"><color rgba="0.2 0.35 0.9 1.0"/></material>
  <material name="axis4"><color rgba="0.95 0.75 0.1 1.0"/></material>
  <material name="axis5"><color rgba="0.75 0.25 0.8 1.0"/></material>
  <material name="axis6"><color rgba="0.1 0.75 0.8 1.0"/></material>
  <link name="base_link">
    <visual><origin xyz="0.0 0.0 -0.6875" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.42350000000000004" length="1.375"/></geometry><material name="base"/></visual>
    <collision><origin xyz="0.0 0.0 -0.6875" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.42350000000000004" length="1.375"/></geometry></collision>
    <inertial><mass value="5.0"/><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><inertia ixx="25.208333333333332" ixy="0.0" ixz="0.0" iyy="25.208333333333332" iyz="0.0" izz="25.208333333333332"/></inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100.0" velocity="2.0"/>
  </joint>
  <link name="link1">
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.275" length="1.21"/></geometry><material name="axis1"/></visual>
    <collision><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.275" length="1.21"/></geometry></collision>
    <inertial><mass value="1.0"/><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><inertia ixx="0.3151041666666667" ixy="0.0" ixz="0.0" iyy="0.3151041666666667" iyz="0.0" izz="0.3151041666666667"/></inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0.0 0.0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100.0" velocity="2.0"/>
  </joint>
  <link name="link2">
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.275" length="1.21"/></geometry><material name="axis2"/></visual>
    <collision><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.275" length="1.21"/></geometry></collision>
    <visual><origin xyz="1.5 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/><geometry><cylinder radius="0.1925" length="3.0"/></geometry><material name="link"/></visual>
    <collision><origin xyz="1.5 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/><geometry><cylinder radius="0.1925" length="3.0"/></geometry></collision>
    <inertial><mass value="1.0"/><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><inertia ixx="0.3151041666666667" ixy="0.0" ixz="0.0" iyy="0.3151041666666667" iyz="0.0" izz="0.3151041666666667"/></inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="3.0 0.0 0.0" rpy="0.0 0.0 0.0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100.0" velocity="2.0"/>
  </joint>
  <link name="link3">
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.275" length="1.21"/></geometry><material name="axis3"/></visual>
    <collision><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.275" length="1.21"/></geometry></collision>
    <inertial><mass value="1.0"/><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><inertia ixx="0.3151041666666667" ixy="0.0" ixz="0.0" iyy="0.3151041666666667" iyz="0.0" izz="0.3151041666666667"/></inertial>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0.0 0.0 0.0" rpy="-1.5707963267948966 0.0 0.0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100.0" velocity="2.0"/>
  </joint>
  <link name="link4">
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.275" length="1.21"/></geometry><material name="axis4"/></visual>
    <collision><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.275" length="1.21"/></geometry></collision>
    <visual><origin xyz="0.0 0.0 1.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.1925" length="2.0"/></geometry><material name="link"/></visual>
    <collision><origin xyz="0.0 0.0 1.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.1925" length="2.0"/></geometry></collision>
    <inertial><mass value="1.0"/><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><inertia ixx="0.3151041666666667" ixy="0.0" ixz="0.0" iyy="0.3151041666666667" iyz="0.0" izz="0.3151041666666667"/></inertial>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0.0 0.0 2.0" rpy="1.5707963267948966 0.0 0.0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100.0" velocity="2.0"/>
  </joint>
  <link name="link5">
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.275" length="1.21"/></geometry><material name="axis5"/></visual>
    <collision><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.275" length="1.21"/></geometry></collision>
    <visual><origin xyz="0.25 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/><geometry><cylinder radius="0.1925" length="0.5"/></geometry><material name="link"/></visual>
    <collision><origin xyz="0.25 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/><geometry><cylinder radius="0.1925" length="0.5"/></geometry></collision>
    <inertial><mass value="1.0"/><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><inertia ixx="0.3151041666666667" ixy="0.0" ixz="0.0" iyy="0.3151041666666667" iyz="0.0" izz="0.3151041666666667"/></inertial>
  </link>
  <joint name="joint6" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0.5 0.0 0.0" rpy="-1.5707963267948966 0.0 0.0"/><axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="100.0" velocity="2.0"/>
  </joint>
  <link name="link6">
    <visual><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.275" length="1.21"/></geometry><material name="axis6"/></visual>
    <collision><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><geometry><cylinder radius="0.275" length="1.21"/></geometry></collision>
    <visual><origin xyz="0.0 0.0 0.605" rpy="0.0 0.0 0.0"/><geometry><box size="0.66 0.66 0.165"/></geometry><material name="link"/></visual>
    <collision><origin xyz="0.0 0.0 0.605" rpy="0.0 0.0 0.0"/><geometry><box size="0.66 0.66 0.165"/></geometry></collision>
    <inertial><mass value="1.0"/><origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/><inertia ixx="0.3151041666666667" ixy="0.0" ixz="0.0" iyy="0.3151041666666667" iyz="0.0" izz="0.3151041666666667"/></inertial>
  </link>
  <joint name="tool0_joint" type="fixed">
    <parent link="link6"/><child link="tool0"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="tool0"/>
</robot>
