<?xml version="1.0"?>
<!-- Vigil's composition: the KUKA LBR Med 7 R800 of data/real/lbr_med7_zed2i/urdf/med7.urdf (hand expansion of
     lbr_description/urdf/med7/med7.xacro from lbr-stack/lbr_fri_ros2_stack, Apache-2.0,
     ../../real/lbr_med7_zed2i/LICENSE.lbr_fri_ros2_stack), unchanged except: its visual elements are left out
     (their meshes are not in this repository), and it stands on a table, a 1.0 x 0.8 x 0.75 m box whose top
     centre holds the arm's base lbr_link_0. The world frame is the floor under the table's centre. -->
<robot name="med7_on_table">
  <link name="table">
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0.375"/>
      <geometry><box size="1.0 0.8 0.75"/></geometry>
    </collision>
  </link>
  <joint name="table_top" type="fixed">
    <parent link="table"/>
    <child link="lbr_floating_link"/>
    <origin rpy="0 0 0" xyz="0 0 0.75"/>
  </joint>
  <!-- KDL requires a link without inertia -->
  <link name="lbr_floating_link"/>
  <joint name="lbr_floating_joint" type="fixed">
    <parent link="lbr_floating_link"/>
    <child link="lbr_link_0"/>
  </joint>
  <link name="lbr_link_0">
    <inertial>
      <origin rpy="0 0 0" xyz="-0.001896 0.0 0.076263"/>
      <mass value="7.143112"/>
      <inertia ixx="0.038694" ixy="0.0" ixz="-0.000686" iyy="0.039461" iyz="0.0" izz="0.054387"/>
    </inertial>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <mesh filename="../../real/lbr_med7_zed2i/meshes/collision/link_0.stl"/>
      </geometry>
    </collision>
  </link>
  <joint name="lbr_A1" type="revolute">
    <origin rpy="0 0 0" xyz="0.0 0.0 0.1475"/>
    <parent link="lbr_link_0"/>
    <child link="lbr_link_1"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="200.0" lower="-2.9670597283903604" upper="2.9670597283903604" velocity="1.710422666954443"/>
    <dynamics damping="10.0" friction="0.1"/>
  </joint>
  <link name="lbr_link_1">
    <inertial>
      <origin rpy="0 0 0" xyz="0.0 -0.034819 0.123299"/>
      <mass value="3.271499"/>
      <inertia ixx="0.020611" ixy="0.0" ixz="0.0" iyy="0.019667" iyz="0.00366" izz="0.00729"/>
    </inertial>
    <collision>
      <origin rpy="0 0 0" xyz="0.0 0.0 -0.1475"/>
      <geometry>
        <mesh filename="../../real/lbr_med7_zed2i/meshes/collision/link_1.stl"/>
      </geometry>
    </collision>
  </link>
  <joint name="lbr_A2" type="revolute">
    <origin rpy="0 0 0" xyz="0.0 -0.0105 0.1925"/>
    <parent link="lbr_link_1"/>
    <child link="lbr_link_2"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="200.0" lower="-2.0943951023931953" upper="2.0943951023931953" velocity="1.710422666954443"/>
    <dynamics damping="10.0" friction="0.1"/>
  </joint>
  <link name="lbr_link_2">
    <inertial>
      <origin rpy="0 0 0" xyz="0.0 0.039793 0.086944"/>
      <mass value="3.886413"/>
      <inertia ixx="0.030552" ixy="0.0" ixz="0.0" iyy="0.028995" iyz="0.005676" izz="0.009317"/>
    </inertial>
    <collision>
      <origin rpy="0 0 0" xyz="0.0 0.0105 -0.34"/>
      <geometry>
        <mesh filename="../../real/lbr_med7_zed2i/meshes/collision/link_2.stl"/>
      </geometry>
    </collision>
  </link>
  <joint name="lbr_A3" type="revolute">
    <origin rpy="0 0 0" xyz="0.0 0.0105 0.2075"/>
    <parent link="lbr_link_2"/>
    <child link="lbr_link_3"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="200.0" lower="-2.9670597283903604" upper="2.9670597283903604" velocity="1.7453292519943295"/>
    <dynamics damping="10.0" friction="0.1"/>
  </joint>
  <link name="lbr_link_3">
    <inertial>
      <origin rpy="0 0 0" xyz="0.0 0.034819 0.123299"/>
      <mass value="3.271499"/>
      <inertia ixx="0.020611" ixy="0.0" ixz="0.0" iyy="0.019667" iyz="-0.00366" izz="0.00729"/>
    </inertial>
    <collision>
      <origin rpy="0 0 0" xyz="0.0 0.0 -0.5475"/>
      <geometry>
        <mesh filename="../../real/lbr_med7_zed2i/meshes/collision/link_3.stl"/>
      </geometry>
    </collision>
  </link>
  <joint name="lbr_A4" type="revolute">
    <origin rpy="0 0 0" xyz="0.0 0.0105 0.1925"/>
    <parent link="lbr_link_3"/>
    <child link="lbr_link_4"/>
    <axis xyz="0.0 -1.0 0.0"/>
    <limit effort="200.0" lower="-2.0943951023931953" upper="2.0943951023931953" velocity="2.2689280275926285"/>
    <dynamics damping="10.0" friction="0.1"/>
  </joint>
  <link name="lbr_link_4">
    <inertial>
      <origin rpy="0 0 0" xyz="0.0 -0.039793 0.086944"/>
      <mass value="3.886411"/>
      <inertia ixx="0.030547" ixy="0.0" ixz="0.0" iyy="0.028993" iyz="-0.005676" izz="0.009313"/>
    </inertial>
    <collision>
      <origin rpy="0 0 0" xyz="0.0 -0.0105 -0.74"/>
      <geometry>
        <mesh filename="../../real/lbr_med7_zed2i/meshes/collision/link_4.stl"/>
      </geometry>
    </collision>
  </link>
  <joint name="lbr_A5" type="revolute">
    <origin rpy="0 0 0" xyz="0.0 -0.0105 0.2075"/>
    <parent link="lbr_link_4"/>
    <child link="lbr_link_5"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="200.0" lower="-2.9670597283903604" upper="2.9670597283903604" velocity="2.443460952792061"/>
    <dynamics damping="10.0" friction="0.1"/>
  </joint>
  <link name="lbr_link_5">
    <inertial>
      <origin rpy="0 0 0" xyz="0.0 -0.029824 0.076267"/>
      <mass value="1.474048"/>
      <inertia ixx="0.008179" ixy="0.0" ixz="0.0" iyy="0.006879" iyz="0.002704" izz="0.003709"/>
    </inertial>
    <collision>
      <origin rpy="0 0 0" xyz="0.0 0.0 -0.9475"/>
      <geometry>
        <mesh filename="../../real/lbr_med7_zed2i/meshes/collision/link_5.stl"/>
      </geometry>
    </collision>
  </link>
  <joint name="lbr_A6" type="revolute">
    <origin rpy="0 0 0" xyz="0.0 -0.0707 0.1925"/>
    <parent link="lbr_link_5"/>
    <child link="lbr_link_6"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="200.0" lower="-2.0943951023931953" upper="2.0943951023931953" velocity="3.141592653589793"/>
    <dynamics damping="10.0" friction="0.1"/>
  </joint>
  <link name="lbr_link_6">
    <inertial>
      <origin rpy="0 0 0" xyz="-1.000e-06 7.102e-02 4.953e-03"/>
      <mass value="2.316911"/>
      <inertia ixx="0.006813" ixy="0.0" ixz="0.0" iyy="0.006559" iyz="0.0003" izz="0.004462"/>
    </inertial>
    <collision>
      <origin rpy="0 0 0" xyz="0.0 0.0707 -1.14"/>
      <geometry>
        <mesh filename="../../real/lbr_med7_zed2i/meshes/collision/link_6.stl"/>
      </geometry>
    </collision>
  </link>
  <joint name="lbr_A7" type="revolute">
    <origin rpy="0 0 0" xyz="0.0 0.0707 0.091"/>
    <parent link="lbr_link_6"/>
    <child link="lbr_link_7"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit effort="200.0" lower="-3.0543261909900763" upper="3.0543261909900763" velocity="3.141592653589793"/>
    <dynamics damping="10.0" friction="0.1"/>
  </joint>
  <link name="lbr_link_7">
    <inertial>
      <origin rpy="0 0 0" xyz="3.0000e-06 -2.0000e-06 1.3782e-02"/>
      <mass value="0.250108"/>
      <inertia ixx="0.000165" ixy="0.0" ixz="0.0" iyy="0.000165" iyz="0.0" izz="0.000288"/>
    </inertial>
    <collision>
      <origin rpy="0 0 0" xyz="0.0 0.0 -1.231"/>
      <geometry>
        <mesh filename="../../real/lbr_med7_zed2i/meshes/collision/link_7.stl"/>
      </geometry>
    </collision>
  </link>
  <joint name="lbr_joint_ee" type="fixed">
    <parent link="lbr_link_7"/>
    <child link="lbr_link_ee"/>
    <origin xyz="0 0 0.035" rpy="0 0 0"/>
  </joint>
  <link name="lbr_link_ee"/>
</robot>
