<?xml version="1.0"?>
<!-- A 2-RPR standing in a vertical plane: the worked example of
     docs/guide/robots.md ("Bring your own robot"), loaded by
     examples/custom_robot.py with its loop file two_rpr.yaml.

     Two legs from the base points A1 = (0, 0) and A2 = (0.6, 0) m meet at
     the end point E. Each leg is a cylinder that turns about A_i (a passive
     revolute) and a rod that slides in it (the actuated prismatic joint:
     its coordinate is the leg length rho_i = |A_i E| [m]); the legs are
     pinned together at E. A payload of 1 kg rides at E.

     A URDF can only describe a tree, so the loop is cut at the pin E: what
     is left is two serial legs, each ending in a frame at its side of E
     (effector on leg 1, leg2_tip on leg 2). The loop file says that these
     two frames coincide. Every joint has one coordinate (revolute or
     prismatic), every axis is z (revolute) or in the xy plane (prismatic).

     The <visual> elements are what the meshcat replay draws (the colours
     are the shipped kinds'); they do not enter the dynamics. -->
<robot name="two_rpr">
  <!-- [materials] -->
  <material name="base"><color rgba="0.35 0.35 0.38 1.0"/></material>
  <material name="cylinder"><color rgba="0.2 0.45 0.8 1.0"/></material>
  <material name="rod"><color rgba="0.85 0.45 0.1 1.0"/></material>
  <material name="effector"><color rgba="0.25 0.65 0.3 1.0"/></material>
  <!-- [/materials] -->

  <!-- [base] -->
  <!-- the base: a plate under each pivot, A1 and A2 -->
  <link name="base">
    <visual name="base_a1">
      <origin xyz="0.0 0.0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.02"/></geometry>
      <material name="base"/>
    </visual>
    <visual name="base_a2">
      <origin xyz="0.6 0.0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.02"/></geometry>
      <material name="base"/>
    </visual>
  </link>
  <!-- [/base] -->

  <!-- [leg1] -->
  <!-- leg 1: passive revolute at A1, angle alpha_1 of the leg from +x [rad] -->
  <joint name="leg1_pivot" type="revolute">
    <parent link="base"/>
    <child link="leg1_cylinder"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-12.566" upper="12.566" effort="1000" velocity="100"/>
  </joint>
  <!-- the cylinder: its x axis is the leg axis; centre of mass 0.15 m from A1 -->
  <link name="leg1_cylinder">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.01"/>
    </inertial>
    <visual name="leg1_cylinder_barrel">
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.3"/></geometry>
      <material name="cylinder"/>
    </visual>
    <visual name="leg1_cylinder_pivot">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.02"/></geometry>
      <material name="cylinder"/>
    </visual>
  </link>
  <!-- the actuator: the rod slides along the cylinder's x axis; its
       coordinate is rho_1 = |A1 E| [m], the stroke 0.25-0.9 m -->
  <joint name="leg1_slider" type="prismatic">
    <parent link="leg1_cylinder"/>
    <child link="leg1_rod"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.25" upper="0.9" effort="1000" velocity="10"/>
  </joint>
  <!-- the rod: its origin is E; it reaches 0.4 m back towards A1, centre of
       mass in its middle -->
  <link name="leg1_rod">
    <inertial>
      <origin xyz="-0.2 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0035" ixy="0" ixz="0" iyy="0.0035" iyz="0" izz="0.007"/>
    </inertial>
    <visual name="leg1_rod_shaft">
      <origin xyz="-0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.012" length="0.4"/></geometry>
      <material name="rod"/>
    </visual>
  </link>
  <!-- the end point E on leg 1's side of the cut, with the payload: 1 kg,
       inertia about E 1e-4 kg m^2 -->
  <joint name="effector_joint" type="fixed">
    <parent link="leg1_rod"/>
    <child link="effector"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
  </joint>
  <link name="effector">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00005" ixy="0" ixz="0" iyy="0.00005" iyz="0" izz="0.0001"/>
    </inertial>
    <visual name="effector_payload">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="effector"/>
    </visual>
  </link>
  <!-- [/leg1] -->

  <!-- [leg2] -->
  <!-- leg 2: the same from A2 = (0.6, 0) m; its end frame leg2_tip is E on
       leg 2's side of the cut (no mass of its own) -->
  <joint name="leg2_pivot" type="revolute">
    <parent link="base"/>
    <child link="leg2_cylinder"/>
    <origin xyz="0.6 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-12.566" upper="12.566" effort="1000" velocity="100"/>
  </joint>
  <link name="leg2_cylinder">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.01"/>
    </inertial>
    <visual name="leg2_cylinder_barrel">
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.025" length="0.3"/></geometry>
      <material name="cylinder"/>
    </visual>
    <visual name="leg2_cylinder_pivot">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.02"/></geometry>
      <material name="cylinder"/>
    </visual>
  </link>
  <joint name="leg2_slider" type="prismatic">
    <parent link="leg2_cylinder"/>
    <child link="leg2_rod"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.25" upper="0.9" effort="1000" velocity="10"/>
  </joint>
  <link name="leg2_rod">
    <inertial>
      <origin xyz="-0.2 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0035" ixy="0" ixz="0" iyy="0.0035" iyz="0" izz="0.007"/>
    </inertial>
    <visual name="leg2_rod_shaft">
      <origin xyz="-0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.012" length="0.4"/></geometry>
      <material name="rod"/>
    </visual>
  </link>
  <joint name="leg2_tip_joint" type="fixed">
    <parent link="leg2_rod"/>
    <child link="leg2_tip"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
  </joint>
  <link name="leg2_tip"/>
  <!-- [/leg2] -->
</robot>
