<?xml version="1.0"?>
<!--
  FANUC M-20iA/20M, written by hand for jaxplan (see README.md).
  Structure, frame/axis convention, joint names and fixed frames: ros-industrial/fanuc @ 8fee5e30e535 (melodic-devel),
    fanuc_m20ia_support/urdf/m20ia_macro.xacro (standard M-20iA, BSD).
  20M arm lengths (J3-J4 offset 0.150, forearm 0.860): ros-industrial fanuc_cr35ia_support/urdf/cr35ia_macro.xacro
    (same arm as the M-20iA/20M and /35M; base height 0.525 as on the M-20iA), cross-checked with UnderAutomation
    ArmKinematicModels, the RoboDK-derived sshaizkhan/fanuc_robot_descriptions and the UNISA M-20iA/35M model.
  Limits/velocities: thesis table == robotkinematicscatalogue 1.1.2 (ARC Mate 120iC).
  CAVEAT: FANUC J3 is ground-referenced (J2/J3 coupling, J23_factor = 1): the real controller limit is
    -185 deg <= q3 - q2 <= +275.6 deg. Here, as in ros-industrial, the FANUC numbers are written as box limits on q3.
  effort: FANUC publishes no joint torques (ros-industrial writes effort="0"); a large placeholder 10000 is used.
  Meshes: the STANDARD M-20iA collision STLs from fanuc_m20ia_support/meshes/m20ia/collision (BSD), identity origins.
    The 20M forearm (0.860 / 0.150) differs from the standard one (0.835 / 0.250), so link_3/link_4 visuals are approximate.
-->
<robot name="fanuc_m20ia20m">
  <link name="base_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/base_link.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/base_link.stl"/></geometry>
    </collision>
  </link>
  <link name="link_1">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/link_1.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/link_1.stl"/></geometry>
    </collision>
  </link>
  <link name="link_2">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/link_2.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/link_2.stl"/></geometry>
    </collision>
  </link>
  <link name="link_3">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/link_3_20m.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/link_3_20m.stl"/></geometry>
    </collision>
  </link>
  <link name="link_4">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/link_4_20m.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/link_4_20m.stl"/></geometry>
    </collision>
  </link>
  <link name="link_5">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/link_5.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/link_5.stl"/></geometry>
    </collision>
  </link>
  <link name="link_6">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/link_6.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/link_6.stl"/></geometry>
    </collision>
  </link>
  <link name="flange"/>
  <link name="tool0"/>
  <link name="base"/>

  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.525" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.2288591" upper="3.2288591" effort="10000.0" velocity="3.4033920"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0.150 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.7453293" upper="2.7925268" effort="10000.0" velocity="3.0543262"/>
  </joint>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.790" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.2288591" upper="4.8101274" effort="10000.0" velocity="3.1415927"/>
  </joint>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 0.150" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-3.4906585" upper="3.4906585" effort="10000.0" velocity="7.0685835"/>
  </joint>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0.860 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.4434610" upper="2.4434610" effort="10000.0" velocity="7.0685835"/>
  </joint>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0.100 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-7.8539816" upper="7.8539816" effort="10000.0" velocity="10.7337749"/>
  </joint>
  <joint name="base_link-base" type="fixed">
    <parent link="base_link"/>
    <child link="base"/>
    <origin xyz="0 0 0.525" rpy="0 0 0"/>
  </joint>
  <joint name="joint_6-flange" type="fixed">
    <parent link="link_6"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="link_6-tool0" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="3.141592653589793 -1.570796326794897 0"/>
  </joint>
</robot>
