<?xml version="1.0"?>
<!--
  Vigil's default robot: a KUKA LBR iiwa 14 R820 on a Clearpath Ridgeback
  omnidirectional base, in the spirit of the paper's KUKA OmniRob + LWR IV.

  The planar base joints (x, y, yaw) are not in this file: the robot YAML says
  `base: omni` and Vigil adds them in the world frame ahead of the root link
  `base_footprint` (paper, Section III-A).

  Frames:
    base_footprint  on the floor, under the base centre (z = 0 is the floor).
    base_link       Ridgeback base frame, 0.026 m above the floor (wheel contact).
    iiwa_link_0     arm mount, 0.28 m above base_link, centred.
    iiwa_link_0..7  iiwa kinematics and limits copied unchanged from Drake's
                    iiwa14_spheres_dense_collision.urdf (BSD-3, LICENSE-drake.txt),
                    itself derived from iiwa_stack (BSD-2, LICENSE-iiwa_stack.txt).
    iiwa_link_ee    Drake's tool frame, 0.045 m past the flange.

  Collision geometry is the real meshes: iiwa_stack's collision STLs (in the
  same link frames) and the Ridgeback's body-collision.stl from
  ocs2_robotic_assets (Apache-2.0, LICENSE-ocs2_robotic_assets.txt).
  The sphere model used by the controller lives in omni_iiwa14.yaml.
-->
<robot name="omni_iiwa14">
  <link name="base_footprint"/>
  <joint name="base_footprint_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin rpy="0 0 0" xyz="0 0 0.026"/>
  </joint>
  <link name="base_link">
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <mesh filename="meshes/ridgeback/body-collision.stl"/>
      </geometry>
    </collision>
  </link>
  <joint name="arm_mount_joint" type="fixed">
    <parent link="base_link"/>
    <child link="iiwa_link_0"/>
    <origin rpy="0 0 0" xyz="0 0 0.28"/>
  </joint>
  <link name="iiwa_link_0">
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry><mesh filename="meshes/iiwa14/link_0.stl"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_joint_1" type="revolute">
    <parent link="iiwa_link_0"/>
    <child link="iiwa_link_1"/>
    <origin rpy="0 0 0" xyz="0 0 0.1575"/>
    <axis xyz="0 0 1"/>
    <limit effort="320" lower="-2.96705972839" upper="2.96705972839" velocity="1.4835298641951802"/>
  </joint>
  <link name="iiwa_link_1">
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry><mesh filename="meshes/iiwa14/link_1.stl"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_joint_2" type="revolute">
    <parent link="iiwa_link_1"/>
    <child link="iiwa_link_2"/>
    <origin rpy="1.570796326794897 0 3.141592653589793" xyz="0 0 0.2025"/>
    <axis xyz="0 0 1"/>
    <limit effort="320" lower="-2.09439510239" upper="2.09439510239" velocity="1.4835298641951802"/>
  </joint>
  <link name="iiwa_link_2">
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry><mesh filename="meshes/iiwa14/link_2.stl"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_joint_3" type="revolute">
    <parent link="iiwa_link_2"/>
    <child link="iiwa_link_3"/>
    <origin rpy="1.570796326794897 0 3.141592653589793" xyz="0 0.2045 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="176" lower="-2.96705972839" upper="2.96705972839" velocity="1.7453292519943295"/>
  </joint>
  <link name="iiwa_link_3">
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry><mesh filename="meshes/iiwa14/link_3.stl"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_joint_4" type="revolute">
    <parent link="iiwa_link_3"/>
    <child link="iiwa_link_4"/>
    <origin rpy="1.570796326794897 0 0" xyz="0 0 0.2155"/>
    <axis xyz="0 0 1"/>
    <limit effort="176" lower="-2.09439510239" upper="2.09439510239" velocity="1.3089969389957472"/>
  </joint>
  <link name="iiwa_link_4">
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry><mesh filename="meshes/iiwa14/link_4.stl"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_joint_5" type="revolute">
    <parent link="iiwa_link_4"/>
    <child link="iiwa_link_5"/>
    <origin rpy="-1.570796326794897 3.141592653589793 0" xyz="0 0.1845 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="110" lower="-2.96705972839" upper="2.96705972839" velocity="2.2689280275926285"/>
  </joint>
  <link name="iiwa_link_5">
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry><mesh filename="meshes/iiwa14/link_5.stl"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_joint_6" type="revolute">
    <parent link="iiwa_link_5"/>
    <child link="iiwa_link_6"/>
    <origin rpy="1.570796326794897 0 0" xyz="0 0 0.2155"/>
    <axis xyz="0 0 1"/>
    <limit effort="40" lower="-2.09439510239" upper="2.09439510239" velocity="2.356194490192345"/>
  </joint>
  <link name="iiwa_link_6">
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry><mesh filename="meshes/iiwa14/link_6.stl"/></geometry>
    </collision>
  </link>
  <joint name="iiwa_joint_7" type="revolute">
    <parent link="iiwa_link_6"/>
    <child link="iiwa_link_7"/>
    <origin rpy="-1.570796326794897 3.141592653589793 0" xyz="0 0.081 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="40" lower="-3.05432619099" upper="3.05432619099" velocity="2.356194490192345"/>
  </joint>
  <link name="iiwa_link_7">
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry><mesh filename="meshes/iiwa14/link_7.stl"/></geometry>
    </collision>
  </link>
  <joint name="tool0_joint" type="fixed">
    <parent link="iiwa_link_7"/>
    <child link="iiwa_link_ee"/>
    <origin rpy="0 -1.570796326794897 0" xyz="0 0 0.045"/>
  </joint>
  <link name="iiwa_link_ee"/>
</robot>
