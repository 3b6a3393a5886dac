<?xml version="1.0"?>
<!--
  Universal Robots UR10 (CB3), written by hand for jaxplan.
  Kinematics: ros-industrial/universal_robot @ a7a2c5459b97 (noetic-devel),
    ur_description/config/ur10/default_kinematics.yaml + ur_description/urdf/inc/ur_macro.xacro
    ("variant A", modern ros-industrial / ROS 2 link frames; all revolute axes are +z, link frames = DH frames).
  Limits: ur_description/config/ur10/joint_limits.yaml (elbow artificially limited to +-pi as in ros-industrial).
  Meshes: ur_description/meshes/ur10/collision/*.stl (BSD), mesh origins from ur_macro.xacro.
  License of source data: BSD (ur_description/package.xml). See README.md.
-->
<robot name="ur10">
  <link name="base_link"/>

  <link name="base_link_inertia">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
      <geometry><mesh filename="meshes/base.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
      <geometry><mesh filename="meshes/base.stl"/></geometry>
    </collision>
    <inertial>
      <mass value="4.0"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <inertia ixx="0.0061063308908" ixy="0" ixz="0" iyy="0.0061063308908" iyz="0" izz="0.01125"/>
    </inertial>
  </link>

  <link name="shoulder_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
      <geometry><mesh filename="meshes/shoulder.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
      <geometry><mesh filename="meshes/shoulder.stl"/></geometry>
    </collision>
    <inertial>
      <mass value="7.778"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <inertia ixx="0.0314743125769" ixy="0" ixz="0" iyy="0.0314743125769" iyz="0" izz="0.021875625"/>
    </inertial>
  </link>

  <link name="upper_arm_link">
    <visual>
      <origin xyz="0 0 0.220941" rpy="1.570796326794897 0 -1.570796326794897"/>
      <geometry><mesh filename="meshes/upperarm.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.220941" rpy="1.570796326794897 0 -1.570796326794897"/>
      <geometry><mesh filename="meshes/upperarm.stl"/></geometry>
    </collision>
    <inertial>
      <mass value="12.93"/>
      <origin xyz="-0.306 0 0.175" rpy="0 1.570796326794897 0"/>
      <inertia ixx="0.421753803798" ixy="0" ixz="0" iyy="0.421753803798" iyz="0" izz="0.036365625"/>
    </inertial>
  </link>

  <link name="forearm_link">
    <visual>
      <origin xyz="0 0 0.049042" rpy="1.570796326794897 0 -1.570796326794897"/>
      <geometry><mesh filename="meshes/forearm.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.049042" rpy="1.570796326794897 0 -1.570796326794897"/>
      <geometry><mesh filename="meshes/forearm.stl"/></geometry>
    </collision>
    <inertial>
      <mass value="3.87"/>
      <origin xyz="-0.28615 0 0.049042" rpy="0 1.570796326794897 0"/>
      <inertia ixx="0.111069694097" ixy="0" ixz="0" iyy="0.111069694097" iyz="0" izz="0.010884375"/>
    </inertial>
  </link>

  <link name="wrist_1_link">
    <visual>
      <origin xyz="0 0 -0.1149" rpy="1.570796326794897 0 0"/>
      <geometry><mesh filename="meshes/wrist1.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.1149" rpy="1.570796326794897 0 0"/>
      <geometry><mesh filename="meshes/wrist1.stl"/></geometry>
    </collision>
    <inertial>
      <mass value="1.96"/>
      <origin xyz="0 0 0" rpy="1.570796326794897 0 0"/>
      <inertia ixx="0.0051082479567" ixy="0" ixz="0" iyy="0.0051082479567" iyz="0" izz="0.0055125"/>
    </inertial>
  </link>

  <link name="wrist_2_link">
    <visual>
      <origin xyz="0 0 -0.1158" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/wrist2.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.1158" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/wrist2.stl"/></geometry>
    </collision>
    <inertial>
      <mass value="1.96"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <inertia ixx="0.0051082479567" ixy="0" ixz="0" iyy="0.0051082479567" iyz="0" izz="0.0055125"/>
    </inertial>
  </link>

  <link name="wrist_3_link">
    <visual>
      <origin xyz="0 0 -0.0922" rpy="1.570796326794897 0 0"/>
      <geometry><mesh filename="meshes/wrist3.stl"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0922" rpy="1.570796326794897 0 0"/>
      <geometry><mesh filename="meshes/wrist3.stl"/></geometry>
    </collision>
    <inertial>
      <mass value="0.202"/>
      <origin xyz="0 0 -0.01525" rpy="0 0 0"/>
      <inertia ixx="0.000117922" ixy="0" ixz="0" iyy="0.000117922" iyz="0" izz="0.000204525"/>
    </inertial>
  </link>

  <link name="flange"/>
  <link name="tool0"/>
  <link name="base"/>

  <joint name="base_link-base_link_inertia" type="fixed">
    <parent link="base_link"/>
    <child link="base_link_inertia"/>
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
  </joint>

  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link_inertia"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.1273" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="330.0" velocity="2.0943951"/>
  </joint>

  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="330.0" velocity="2.0943951"/>
  </joint>

  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.612 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1415927" upper="3.1415927" effort="150.0" velocity="3.1415927"/>
  </joint>

  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.5723 0 0.163941" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="56.0" velocity="3.1415927"/>
  </joint>

  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 -0.1157 -2.373046667922381e-11" rpy="1.570796327 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="56.0" velocity="3.1415927"/>
  </joint>

  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0.0922 -1.890549161812011e-11" rpy="1.570796326589793 3.141592653589793 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="56.0" velocity="3.1415927"/>
  </joint>

  <joint name="wrist_3-flange" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 -1.570796326794897 -1.570796326794897"/>
  </joint>

  <joint name="flange-tool0" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="1.570796326794897 0 1.570796326794897"/>
  </joint>

  <!-- UR controller "Base" frame (rotated pi about z w.r.t. base_link) -->
  <joint name="base_link-base_fixed_joint" type="fixed">
    <parent link="base_link"/>
    <child link="base"/>
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
  </joint>
</robot>
