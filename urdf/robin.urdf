<?xml version="1.0"?>
<!-- ROBIN from its D-H table (Table 1), lengths L1..L4 = 0.4 0.3 0.3 0.3 m.
     Written by robin_viewer.urdf (the robin-viewer urdf command); do not edit by hand.
     Link k's frame is the D-H frame F_k; tcp is F7. The report gives no effort or
     velocity limits: URDF requires the attributes, 0.0 here means not given. -->
<robot name="robin">
  <material name="ring">
    <color rgba="0.55 0.56 0.6 1.0"/>
  </material>
  <material name="carriage">
    <color rgba="0.3 0.32 0.38 1.0"/>
  </material>
  <material name="housing">
    <color rgba="0.22 0.42 0.72 1.0"/>
  </material>
  <material name="tube">
    <color rgba="0.86 0.86 0.83 1.0"/>
  </material>
  <material name="probe">
    <color rgba="1.0 0.72 0.1 1.0"/>
  </material>
  <link name="base">
    <visual name="base_ring">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><mesh filename="../meshes/base_ring.stl"/></geometry>
      <material name="ring"/>
    </visual>
  </link>
  <link name="link1">
    <visual name="link1_carriage">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><mesh filename="../meshes/link1_carriage.stl"/></geometry>
      <material name="carriage"/>
    </visual>
    <visual name="link1_housing">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><mesh filename="../meshes/link1_housing.stl"/></geometry>
      <material name="housing"/>
    </visual>
  </link>
  <link name="link2">
    <visual name="link2_tube">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><mesh filename="../meshes/link2_tube.stl"/></geometry>
      <material name="tube"/>
    </visual>
    <visual name="link2_housing">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><mesh filename="../meshes/link2_housing.stl"/></geometry>
      <material name="housing"/>
    </visual>
  </link>
  <link name="link3">
    <visual name="link3_tube">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><mesh filename="../meshes/link3_tube.stl"/></geometry>
      <material name="tube"/>
    </visual>
    <visual name="link3_housing">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><mesh filename="../meshes/link3_housing.stl"/></geometry>
      <material name="housing"/>
    </visual>
  </link>
  <link name="link4">
    <visual name="link4_housing">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><mesh filename="../meshes/link4_housing.stl"/></geometry>
      <material name="housing"/>
    </visual>
  </link>
  <link name="link5">
    <visual name="link5_tube">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><mesh filename="../meshes/link5_tube.stl"/></geometry>
      <material name="tube"/>
    </visual>
    <visual name="link5_housing">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><mesh filename="../meshes/link5_housing.stl"/></geometry>
      <material name="housing"/>
    </visual>
  </link>
  <link name="link6">
    <visual name="link6_housing">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><mesh filename="../meshes/link6_housing.stl"/></geometry>
      <material name="housing"/>
    </visual>
  </link>
  <link name="link7">
    <visual name="link7_tube">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><mesh filename="../meshes/link7_tube.stl"/></geometry>
      <material name="tube"/>
    </visual>
    <visual name="link7_probe">
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><mesh filename="../meshes/link7_probe.stl"/></geometry>
      <material name="probe"/>
    </visual>
  </link>
  <link name="tcp"/>
  <joint name="q1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0.0" velocity="0.0"/>
  </joint>
  <joint name="q2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.0 0.0 0.4" rpy="-1.5707963267948966 0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0.0" velocity="0.0"/>
  </joint>
  <joint name="q3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.0 0.0 0.3" rpy="-1.5707963267948966 0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0.0" velocity="0.0"/>
  </joint>
  <joint name="q4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0.0" velocity="0.0"/>
  </joint>
  <joint name="q5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.0 0.0 0.3" rpy="-1.5707963267948966 0.0 0.0"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0.0" velocity="0.0"/>
  </joint>
  <joint name="q6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.5707963267948966 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0.0" velocity="0.0"/>
  </joint>
  <joint name="q7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0.0 0.0 0.3" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="0.0" velocity="0.0"/>
  </joint>
  <joint name="tcp_fixed" type="fixed">
    <parent link="link7"/>
    <child link="tcp"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
</robot>
