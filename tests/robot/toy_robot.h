#pragma once
// A small URDF written by the tests, with poses computed by hand in
// kinematics_test.cc: a revolute-z, revolute-y, prismatic-x chain with a
// fixed tool frame and a fixed side branch.

#include <string>

namespace vigil::testing {

inline std::string ToyUrdf(const std::string& extra_root_collision = "") {
  return R"(<?xml version="1.0"?>
<robot name="toy">
  <link name="root">)" + extra_root_collision + R"(</link>
  <joint name="j1" type="revolute">
    <parent link="root"/><child link="l1"/>
    <origin xyz="0 0 1" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="1" effort="1"/>
  </joint>
  <link name="l1">
    <collision><origin xyz="0.5 0 0"/><geometry><sphere radius="0.1"/></geometry></collision>
  </link>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="1 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" velocity="2" effort="1"/>
  </joint>
  <link name="l2">
    <collision><origin xyz="0.25 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
  </link>
  <joint name="j3" type="prismatic">
    <parent link="l2"/><child link="l3"/>
    <origin xyz="0.5 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" velocity="0.5" effort="1"/>
  </joint>
  <link name="l3">
    <collision><origin xyz="0 0 0.1"/><geometry><box size="0.1 0.2 0.3"/></geometry></collision>
  </link>
  <joint name="tool" type="fixed">
    <parent link="l3"/><child link="ee"/>
    <origin xyz="0 0 0.2"/>
  </joint>
  <link name="ee"/>
  <joint name="side" type="fixed">
    <parent link="l1"/><child link="sensor"/>
    <origin xyz="0 0.3 0"/>
  </joint>
  <link name="sensor"/>
</robot>
)";
}

}  // namespace vigil::testing
