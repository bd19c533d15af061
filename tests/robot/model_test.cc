#include "robot/model.h"

#include <set>

#include <gtest/gtest.h>

#include "robot/loader.h"
#include "tests/robot/toy_robot.h"
#include "tests/test_utils.h"

namespace vigil::robot {
namespace {

// Toy bodies: {root} –j1– {l1, sensor} –j2– {l2} –j3– {l3, ee}. With one
// sphere per link, the non-adjacent body pairs are root–l2, root–{l3, ee}
// and {l1, sensor}–{l3, ee}: 1 + 2 + 4 = 7 sphere pairs.
Model ToyWithOneSpherePerLink(const testing::TempDir& dir, const std::string& exclude) {
  dir.Write("toy.urdf", testing::ToyUrdf());
  std::string yaml = R"(urdf: toy.urdf
end_effector: ee
base: fixed
home: {j1: 0, j2: 0, j3: 0}
limits: {j1: {acceleration: 1}, j2: {acceleration: 1}, j3: {acceleration: 1}}
spheres:
)";
  for (const char* link : {"root", "l1", "sensor", "l2", "l3", "ee"}) {
    yaml += std::string("  ") + link + ": [{centre: [0, 0, 0], radius: 0.1}]\n";
  }
  yaml += exclude;
  return LoadRobot(dir.Write("toy.yaml", yaml));
}

std::set<std::pair<std::string, std::string>> PairNames(const Model& model) {
  std::set<std::pair<std::string, std::string>> out;
  for (const SelfCollisionPair& pair : model.self_collision_pairs) {
    EXPECT_LT(pair.a, pair.b);
    EXPECT_DOUBLE_EQ(pair.min_distance, 0.2);  // eq. (16): r_a + r_b
    out.emplace(model.links[model.spheres[pair.a].link].name,
                model.links[model.spheres[pair.b].link].name);
  }
  return out;
}

TEST(SelfCollisionPairsTest, SkipSameBodyAndAdjacentBodies) {
  const testing::TempDir dir;
  const Model model = ToyWithOneSpherePerLink(dir, "");
  EXPECT_EQ(model.links[model.FindLink("sensor")].body, model.links[model.FindLink("l1")].body);
  EXPECT_EQ(model.links[model.FindLink("ee")].body, model.links[model.FindLink("l3")].body);
  const std::set<std::pair<std::string, std::string>> expected = {
      {"root", "l2"}, {"root", "l3"}, {"root", "ee"}, {"l1", "l3"},
      {"l1", "ee"},   {"sensor", "l3"}, {"sensor", "ee"}};
  EXPECT_EQ(PairNames(model), expected);
}

TEST(SelfCollisionPairsTest, ExcludeListRemovesLinkPairsInEitherOrder) {
  const testing::TempDir dir;
  const Model model =
      ToyWithOneSpherePerLink(dir, "self_collision: {exclude: [[ee, root], [l1, l3]]}\n");
  const std::set<std::pair<std::string, std::string>> expected = {
      {"root", "l2"}, {"root", "l3"}, {"l1", "ee"}, {"sensor", "l3"}, {"sensor", "ee"}};
  EXPECT_EQ(PairNames(model), expected);
}

}  // namespace
}  // namespace vigil::robot
