// The fitted sphere models of `vigil robot init` and their coverage.

#include <cmath>
#include <sstream>

#include <gtest/gtest.h>

#include "robot/kinematics.h"
#include "robot/loader.h"
#include "robot/robot_init.h"
#include "robot/sphere_fit.h"
#include "tests/test_utils.h"

namespace vigil::robot {
namespace {

using testing::TempDir;

TriangleSoup BoxSurface(const Eigen::Vector3d& centre, const Eigen::Vector3d& size) {
  Link link;
  CollisionPrimitive box;
  box.kind = CollisionPrimitive::Kind::kBox;
  box.X_LG.translation() = centre;
  box.size = size;
  link.primitives.push_back(box);
  return LinkSurface(link);
}

// Truth from geometry: the unit square [0,1]² seen by the unit sphere at its
// corner is a quarter disc, π/4 of it inside. Fails if the sampling were not
// area-weighted and uniform, or the inside test wrong.
TEST(SphereFitTest, CoverageOfAKnownCaseIsAQuarterDisc) {
  TriangleSoup square(3, 6);
  square << 0, 1, 1, 0, 1, 0,  //
      0, 0, 1, 0, 1, 1,        //
      0, 0, 0, 0, 0, 0;
  const std::vector<Sphere> unit = {{0, Eigen::Vector3d::Zero(), 1.0}};
  const SphereCoverage c = MeasureCoverage(square, unit, 0.1, 40000);
  EXPECT_NEAR(c.inside, M_PI / 4, 0.01);  // 4.5 standard errors
  // Within 0.1 of the sphere: the disc of radius 1.1 clipped to the square,
  // 1.21·(π/4 − 2·acos(1/1.1))/... computed as the integral below.
  double within = 0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    const double x = (i + 0.5) / n;
    within += std::min(1.0, std::sqrt(std::max(0.0, 1.21 - x * x))) / n;
  }
  EXPECT_NEAR(c.within_tolerance, within, 0.01);
  EXPECT_NEAR(c.worst_outside_m, std::sqrt(2.0) - 1.0, 0.02);
  EXPECT_NEAR(c.enclosed_volume_m3, 0.0, 1e-15);  // flat: encloses nothing
}

// Fails if UnionVolume counted overlaps twice or sampled a wrong box.
TEST(SphereFitTest, UnionVolumeOfOverlappingSpheres) {
  const double single = 4.0 / 3.0 * M_PI;
  EXPECT_NEAR(UnionVolume({{0, Eigen::Vector3d::Zero(), 1.0}}), single, 0.01 * single);
  // Two unit spheres at distance 1: each cap has height 1/2, volume 5π/24.
  const double lens = 2 * (M_PI * 0.25 * (3 - 0.5) / 3);
  const double two = UnionVolume({{0, Eigen::Vector3d::Zero(), 1.0}, {0, Eigen::Vector3d(1, 0, 0), 1.0}});
  EXPECT_NEAR(two, 2 * single - lens, 0.01 * two);
}

// Fails if a sphere were not grown to its cluster's farthest vertex, if
// triangles were not split (one long face would then need a sphere as big
// as the box), or if max_spheres were ignored. The coverage is measured on
// independent random points of the surface, not on the fitted vertices.
TEST(SphereFitTest, AnElongatedBoxIsCoveredByAStringOfSmallSpheres) {
  if (VIGIL_SANITIZED) {
    // 50 s at -O0 under the sanitizers for what the Release run checks;
    // RobotInitTest below runs the same fit there, smaller.
    GTEST_SKIP() << "the fit's quality is checked in the Release build";
  }
  const Eigen::Vector3d size(0.6, 0.1, 0.08);
  const TriangleSoup surface = BoxSurface(Eigen::Vector3d(0.1, -0.2, 0.3), size);
  SphereFitOptions options;
  options.max_spheres = 6;
  options.max_edge_m = 0.04;  // fewer pieces: this also runs under AddressSanitizer at -O0
  const std::vector<Sphere> spheres = FitSpheres(surface, 3, options);
  ASSERT_GE(spheres.size(), 3u);
  ASSERT_LE(spheres.size(), 6u);
  for (const Sphere& s : spheres) EXPECT_EQ(s.link, 3);
  const SphereCoverage c = MeasureCoverage(surface, spheres, 0.005, 40000, 99);
  EXPECT_EQ(c.inside, 1.0);
  EXPECT_LT(c.worst_outside_m, 1e-9);
  EXPECT_NEAR(c.enclosed_volume_m3, size.prod(), 1e-12);
  // One sphere around the box would hold 4/3 π (0.3055)³ = 0.119 m³, 25
  // times the box; the string holds less than a third of that.
  EXPECT_LT(c.union_volume_m3, 0.04);
  EXPECT_LT(c.union_volume_m3 / size.prod(), 8.0);
}

// A robot YAML from a URDF: it loads as written, with assumed limits, and the
// link pair whose spheres touch at home is excluded.
// Fails if the YAML did not load back (a format slip), if the touching pair
// were left in (home would start in self-collision), or if the acceleration
// rule or the assumed-velocity marks were lost.
TEST(RobotInitTest, WritesAYamlThatLoadsWithItsExclusions) {
  const TempDir dir;
  const auto urdf = dir.Write("two_arms.urdf", R"(<?xml version="1.0"?>
<robot name="bench">
  <link name="root"><collision><origin xyz="0 0 0.05"/><geometry><box size="0.3 0.3 0.1"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="root"/><child link="l1"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1.5" effort="1"/></joint>
  <link name="l1"><collision><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.05" length="0.4"/></geometry></collision></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.4"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="0" effort="1"/></joint>
  <link name="l2"><collision><origin xyz="0 0 -0.25"/><geometry><box size="0.06 0.06 0.3"/></geometry></collision></link>
  <joint name="tool" type="fixed"><parent link="l2"/><child link="ee"/><origin xyz="0 0 0.1"/></joint>
  <link name="ee"/>
</robot>
)");
  RobotInitOptions options;
  options.urdf = urdf;
  options.end_effector = "ee";
  // Small settings: this also runs under AddressSanitizer at -O0, where the
  // defaults take minutes.
  options.configuration_samples = VIGIL_SANITIZED ? 20 : 200;
  options.coverage_samples = VIGIL_SANITIZED ? 500 : 4000;
  options.fit.max_spheres = VIGIL_SANITIZED ? 2 : 4;
  options.fit.max_edge_m = VIGIL_SANITIZED ? 0.1 : 0.05;
  const RobotInit init = InitRobot(options);
  // l2 hangs down inside l1 at home (j2 = 0), its box's bottom on the
  // root's top face: their spheres overlap.
  ASSERT_EQ(init.links.size(), 3u);
  for (const LinkSphereReport& r : init.links) EXPECT_EQ(r.coverage.inside, 1.0) << r.link;
  EXPECT_TRUE(init.velocity_assumed[1]);   // j2 has no velocity in the URDF
  EXPECT_FALSE(init.velocity_assumed[0]);
  EXPECT_DOUBLE_EQ(init.model.dofs[0].a_max, 2.0 * 1.5);

  std::ostringstream yaml;
  WriteRobotYaml(init, options, dir.path(), yaml);
  EXPECT_NE(yaml.str().find("ASSUMED"), std::string::npos);
  const Model model = LoadRobot(dir.Write("bench.yaml", yaml.str()));
  EXPECT_EQ(model.num_dofs(), 2);
  EXPECT_EQ(model.num_spheres(), init.model.num_spheres());
  EXPECT_EQ(model.self_collision_exclude, init.model.self_collision_exclude);
  EXPECT_EQ(model.self_collision_pairs.size(), init.model.self_collision_pairs.size());
  // Home is self-collision free with the exclusions.
  Data data(model);
  ForwardKinematics(model, data, model.home);
  ComputeSphereCentres(model, data);
  for (const SelfCollisionPair& pair : model.self_collision_pairs) {
    EXPECT_GE((data.p_WS.col(pair.a) - data.p_WS.col(pair.b)).norm(), pair.min_distance);
  }
  // root–l2 touch at home: excluded; nothing else is (root–l1 and l1–l2 are
  // adjacent, never paired).
  ASSERT_EQ(init.excluded_at_home.size(), 1u);
  EXPECT_EQ(init.excluded_at_home[0], std::make_pair(std::string("root"), std::string("l2")));
  EXPECT_TRUE(init.excluded_always_touching.empty());
}

}  // namespace
}  // namespace vigil::robot
