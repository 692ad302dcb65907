<?xml version="1.0"?>
<!-- The 2-RPR of two_rpr.urdf with its loop cut through a rigid body
     instead of a joint: the worked example of a 6d loop in
     docs/guide/robots.md ("Cut through a body: a 6d loop"), loaded by
     examples/six_d_loop.py with its loop file two_rpr_6d.yaml.

     The mechanism is the same: legs from A1 = (0, 0) and A2 = (0.6, 0) m,
     a passive revolute at A_i and an actuated prismatic joint (the leg
     length rho_i = |A_i E| [m]) each, pinned together at E, a 1 kg payload
     at E. two_rpr.urdf cuts the loop at the pin E (a 3d loop); this file
     keeps the pin E as a joint (pin_e, on leg 1's side) and cuts leg 2's
     rod in its middle instead, 0.2 m from E. The rod's two halves are on
     the two sides of the cut:

       base -> leg1_pivot -> leg1_cylinder -> leg1_slider -> leg1_rod -> effector (E)
            -> pin_e (R at E) -> leg2_rod_outer (the half at E) -> leg2_cut_outer
       base -> leg2_pivot -> leg2_cylinder -> leg2_slider -> leg2_rod_inner
            (the half on the slider) -> leg2_cut_inner

     The loop file says that the frames leg2_cut_inner and leg2_cut_outer
     coincide, position and rotation (a 6d loop): the halves are welded.

     The halves split the rod of two_rpr.urdf exactly (mass 0.5 kg, centre
     0.2 m behind E, inertia about its centre diag(0.0035, 0.0035, 0.007)
     kg m^2): 0.25 kg each, centres 0.05 m either side of the rod's middle
     (0.25 and 0.15 m behind E), inertia about each centre
     diag(0.00175, 0.001125, 0.002875) kg m^2. The parallel-axis terms
     0.25 * 0.05^2 = 0.000625 kg m^2 (about y and z) make the sums the
     rod's, about its centre and about E (izz 0.0185 + 0.0085 = 0.027).
     Centres at the halves' middles (0.1 m from the rod's) would not do:
     the rod's iyy, 0.0035 kg m^2, is less than those parallel-axis terms
     alone (2 * 0.25 * 0.1^2 = 0.005 kg m^2); its mass is nearer its middle
     than a uniform rod's. Every other link is two_rpr.urdf's. -->
<robot name="two_rpr_6d">
  <material name="base"><color rgba="0.35 0.35 0.38 1.0"/></material>
  <material name="cylinder"><color rgba="0.2 0.45 0.8 1.0"/></material>
  <material name="rod"><color rgba="0.85 0.45 0.1 1.0"/></material>
  <material name="effector"><color rgba="0.25 0.65 0.3 1.0"/></material>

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

  <!-- leg 1: as in two_rpr.urdf -->
  <joint name="leg1_pivot" type="revolute">
    <parent link="base"/>
    <child link="leg1_cylinder"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-12.566" upper="12.566" effort="1000" velocity="100"/>
  </joint>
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
  <joint name="leg1_slider" type="prismatic">
    <parent link="leg1_cylinder"/>
    <child link="leg1_rod"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.25" upper="0.9" effort="1000" velocity="10"/>
  </joint>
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

  <!-- [pin_e] -->
  <!-- the pin E, now a joint of the tree: leg 2's outer rod half turns about
       z at E; its angle is alpha_2 - alpha_1 [rad] (leg 2's direction seen
       from leg 1's rod) -->
  <joint name="pin_e" type="revolute">
    <parent link="effector"/>
    <child link="leg2_rod_outer"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-12.566" upper="12.566" effort="1000" velocity="100"/>
  </joint>
  <!-- the half of leg 2's rod at E: its frame is the whole rod's (origin E,
       x axis from A2 towards E); it spans 0-0.2 m behind E -->
  <link name="leg2_rod_outer">
    <inertial>
      <origin xyz="-0.15 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.00175" ixy="0" ixz="0" iyy="0.001125" iyz="0" izz="0.002875"/>
    </inertial>
    <visual name="leg2_rod_outer_shaft">
      <origin xyz="-0.1 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.012" length="0.2"/></geometry>
      <material name="rod"/>
    </visual>
  </link>
  <!-- the cut on this half's side: the rod's middle, 0.2 m behind E -->
  <joint name="leg2_cut_outer_joint" type="fixed">
    <parent link="leg2_rod_outer"/>
    <child link="leg2_cut_outer"/>
    <origin xyz="-0.2 0.0 0.0" rpy="0 0 0"/>
  </joint>
  <link name="leg2_cut_outer"/>
  <!-- [/pin_e] -->

  <!-- [leg2] -->
  <!-- leg 2: pivot, cylinder and slider as in two_rpr.urdf -->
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
    <child link="leg2_rod_inner"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.25" upper="0.9" effort="1000" velocity="10"/>
  </joint>
  <!-- the half of leg 2's rod on the slider: its frame is where the whole
       rod's was (at rho_2 from A2: E), the half spans 0.2-0.4 m behind it -->
  <link name="leg2_rod_inner">
    <inertial>
      <origin xyz="-0.25 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.00175" ixy="0" ixz="0" iyy="0.001125" iyz="0" izz="0.002875"/>
    </inertial>
    <visual name="leg2_rod_inner_shaft">
      <origin xyz="-0.3 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.012" length="0.2"/></geometry>
      <material name="rod"/>
    </visual>
  </link>
  <!-- the cut on this half's side, at the same point of the rod -->
  <joint name="leg2_cut_inner_joint" type="fixed">
    <parent link="leg2_rod_inner"/>
    <child link="leg2_cut_inner"/>
    <origin xyz="-0.2 0.0 0.0" rpy="0 0 0"/>
  </joint>
  <link name="leg2_cut_inner"/>
  <!-- [/leg2] -->
</robot>
