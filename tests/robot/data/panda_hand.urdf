<?xml version="1.0"?>
<!-- A Franka Emika Panda with its hand, laid out as franka_description's
     panda_arm_hand.urdf is (links panda_link0..8, panda_hand, two fingers;
     panda_finger_joint2 a <mimic> of panda_finger_joint1), written for Vigil's
     tests from Franka's published kinematics (modified Denavit-Hartenberg
     parameters and joint limits of the Panda's datasheet). Collision geometry
     is coarse primitives; the stock file's meshes are not needed for its FK. -->
<robot name="panda">
  <link name="panda_link0"><collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.09" length="0.1"/></geometry></collision></link>
  <joint name="panda_joint1" type="revolute">
    <origin xyz="0 0 0.333" rpy="0 0 0"/><parent link="panda_link0"/><child link="panda_link1"/>
    <axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" velocity="2.1750" effort="87"/>
  </joint>
  <link name="panda_link1"><collision><geometry><sphere radius="0.08"/></geometry></collision></link>
  <joint name="panda_joint2" type="revolute">
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/><parent link="panda_link1"/><child link="panda_link2"/>
    <axis xyz="0 0 1"/><limit lower="-1.7628" upper="1.7628" velocity="2.1750" effort="87"/>
  </joint>
  <link name="panda_link2"><collision><geometry><sphere radius="0.08"/></geometry></collision></link>
  <joint name="panda_joint3" type="revolute">
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/><parent link="panda_link2"/><child link="panda_link3"/>
    <axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" velocity="2.1750" effort="87"/>
  </joint>
  <link name="panda_link3"><collision><geometry><sphere radius="0.07"/></geometry></collision></link>
  <joint name="panda_joint4" type="revolute">
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/><parent link="panda_link3"/><child link="panda_link4"/>
    <axis xyz="0 0 1"/><limit lower="-3.0718" upper="-0.0698" velocity="2.1750" effort="87"/>
  </joint>
  <link name="panda_link4"><collision><geometry><sphere radius="0.07"/></geometry></collision></link>
  <joint name="panda_joint5" type="revolute">
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/><parent link="panda_link4"/><child link="panda_link5"/>
    <axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" velocity="2.6100" effort="12"/>
  </joint>
  <link name="panda_link5"><collision><geometry><sphere radius="0.07"/></geometry></collision></link>
  <joint name="panda_joint6" type="revolute">
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><parent link="panda_link5"/><child link="panda_link6"/>
    <axis xyz="0 0 1"/><limit lower="-0.0175" upper="3.7525" velocity="2.6100" effort="12"/>
  </joint>
  <link name="panda_link6"><collision><geometry><sphere radius="0.06"/></geometry></collision></link>
  <joint name="panda_joint7" type="revolute">
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/><parent link="panda_link6"/><child link="panda_link7"/>
    <axis xyz="0 0 1"/><limit lower="-2.8973" upper="2.8973" velocity="2.6100" effort="12"/>
  </joint>
  <link name="panda_link7"><collision><geometry><sphere radius="0.05"/></geometry></collision></link>
  <joint name="panda_joint8" type="fixed">
    <origin xyz="0 0 0.107" rpy="0 0 0"/><parent link="panda_link7"/><child link="panda_link8"/>
  </joint>
  <link name="panda_link8"/>
  <joint name="panda_hand_joint" type="fixed">
    <parent link="panda_link8"/><child link="panda_hand"/><origin xyz="0 0 0" rpy="0 0 -0.7853981633974483"/>
  </joint>
  <link name="panda_hand"><collision><origin xyz="0 0 0.03"/><geometry><box size="0.06 0.2 0.06"/></geometry></collision></link>
  <joint name="panda_hand_tcp_joint" type="fixed">
    <origin xyz="0 0 0.1034" rpy="0 0 0"/><parent link="panda_hand"/><child link="panda_hand_tcp"/>
  </joint>
  <link name="panda_hand_tcp"/>
  <link name="panda_leftfinger"><collision><origin xyz="0 0.01 0.03"/><geometry><box size="0.02 0.02 0.05"/></geometry></collision></link>
  <link name="panda_rightfinger"><collision><origin xyz="0 -0.01 0.03"/><geometry><box size="0.02 0.02 0.05"/></geometry></collision></link>
  <joint name="panda_finger_joint1" type="prismatic">
    <parent link="panda_hand"/><child link="panda_leftfinger"/><origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 1 0"/><limit effort="100" lower="0.0" upper="0.04" velocity="0.2"/>
  </joint>
  <joint name="panda_finger_joint2" type="prismatic">
    <parent link="panda_hand"/><child link="panda_rightfinger"/><origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/><limit effort="100" lower="0.0" upper="0.04" velocity="0.2"/>
    <mimic joint="panda_finger_joint1"/>
  </joint>
</robot>
