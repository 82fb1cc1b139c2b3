<?xml version="1.0"?>
<!-- apfc built-in SCARA: generic 0.6 m-reach industrial SCARA (R-R-P-R), sized after the
     Adept/Omron Cobra s600 class. Sources and derivations of every figure: SCARA.md
     (same directory). SI units. No meshes; visuals are primitive shapes only.
     Chain: base_link -joint1(RZ)- link1 -joint2(RZ)- link2 -joint3(PZ)- quill
            -joint4(RZ)- tool_link -tool_flange_joint(fixed)- tool_flange
     joint3 frame is flipped (rpy = pi 0 0): quill/tool z axes point DOWN, so
     positive joint3 motion lowers the quill (q3 = 0 top of stroke, 0.2 m bottom). -->
<robot name="scara">
  <material name="base_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="arm_white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="drive_dark"><color rgba="0.2 0.2 0.22 1"/></material>
  <material name="steel"><color rgba="0.7 0.72 0.75 1"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="29.3"/>
      <inertia ixx="0.308383" ixy="0" ixz="0" iyy="0.308383" iyz="0" izz="0.177265"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1935" rpy="0 0 0"/>
      <geometry><cylinder radius="0.11" length="0.387"/></geometry>
      <material name="base_grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.387" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="70.0" velocity="6.7"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.230208 0 0.015" rpy="0 0 0"/>
      <mass value="6"/>
      <inertia ixx="0.0134271" ixy="0" ixz="-0.00853125" iyy="0.108676" iyz="0" izz="0.105186"/>
    </inertial>
    <visual>
      <origin xyz="0.1625 0 0" rpy="0 0 0"/>
      <geometry><box size="0.4 0.12 0.08"/></geometry>
      <material name="arm_white"/>
    </visual>
    <visual>
      <origin xyz="0.325 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.15"/></geometry>
      <material name="drive_dark"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.325 0 -0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="30.0" velocity="12.5"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.168389 0 -0.0266667" rpy="0 0 0"/>
      <mass value="4.5"/>
      <inertia ixx="0.0114217" ixy="0" ixz="0.00259333" iyy="0.0508494" iyz="0" izz="0.0449794"/>
    </inertial>
    <visual>
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.33 0.1 0.07"/></geometry>
      <material name="arm_white"/>
    </visual>
    <visual>
      <origin xyz="0.19 0 -0.075" rpy="0 0 0"/>
      <geometry><box size="0.1 0.08 0.1"/></geometry>
      <material name="drive_dark"/>
    </visual>
    <visual>
      <origin xyz="0.275 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
      <material name="drive_dark"/>
    </visual>
  </link>

  <joint name="joint3" type="prismatic">
    <parent link="link2"/>
    <child link="quill"/>
    <origin xyz="0.275 0 0" rpy="3.14159265358979 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="0.2" effort="200.0" velocity="1.1"/>
  </joint>

  <link name="quill">
    <inertial>
      <origin xyz="0 0 -0.09" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.0147326" ixy="0" ixz="0" iyy="0.0147326" iyz="0" izz="6.5125e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.09" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.42"/></geometry>
      <material name="steel"/>
    </visual>
  </link>

  <joint name="joint4" type="revolute">
    <parent link="quill"/>
    <child link="tool_link"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185" upper="6.283185" effort="5.0" velocity="20.9"/>
  </joint>

  <link name="tool_link">
    <inertial>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="5.16667e-05" ixy="0" ixz="0" iyy="5.16667e-05" iyz="0" izz="9e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.02"/></geometry>
      <material name="steel"/>
    </visual>
  </link>

  <joint name="tool_flange_joint" type="fixed">
    <parent link="tool_link"/>
    <child link="tool_flange"/>
    <origin xyz="0 0 0.02" rpy="0 0 0"/>
  </joint>

  <!-- payload frame: centre of the flange face, z pointing down out of the flange -->
  <link name="tool_flange"/>
</robot>
