<?xml version="1.0"?>
<!-- box_arm.urdf with a root joint of its own: a world link and a floating joint to the hull, which
     load_uvms refuses (the toolkit adds the free-flyer itself). Used by tests/test_info_checks.py. -->
<robot name="box_arm_floating_root">
  <link name="world"/>
  <joint name="base" type="floating">
    <parent link="world"/><child link="hull"/>
  </joint>

  <link name="hull">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="159.0"/>
      <inertia ixx="8.0" ixy="0" ixz="0" iyy="12.0" iyz="0" izz="14.0"/>
    </inertial>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.8 0.6 0.4"/></geometry></collision>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.8 0.6 0.4"/></geometry></visual>
  </link>
  <link name="link1">
    <inertial><origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="2.0"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <collision><origin xyz="0.15 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.04" length="0.3"/></geometry></collision>
    <visual><origin xyz="0.15 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.04" length="0.3"/></geometry></visual>
  </link>
  <link name="link2">
    <inertial><origin xyz="0.15 0 0" rpy="0 0 0"/><mass value="2.0"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <collision><origin xyz="0.15 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.04" length="0.3"/></geometry></collision>
    <visual><origin xyz="0.15 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.04" length="0.3"/></geometry></visual>
  </link>
  <link name="link3">
    <inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.005"/></inertial>
    <collision><origin xyz="0.1 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.03" length="0.2"/></geometry></collision>
    <visual><origin xyz="0.1 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.03" length="0.2"/></geometry></visual>
  </link>
  <link name="ee"/>
  <joint name="yaw" type="revolute">
    <parent link="hull"/><child link="link1"/><origin xyz="0.45 0 0.15" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" velocity="1.0" effort="50"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" velocity="1.0" effort="50"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="link2"/><child link="link3"/><origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" velocity="1.0" effort="30"/>
  </joint>
  <joint name="ee_joint" type="fixed">
    <parent link="link3"/><child link="ee"/><origin xyz="0.2 0 0" rpy="0 0 0"/>
  </joint>
</robot>
