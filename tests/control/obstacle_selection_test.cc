#include "control/obstacle_selection.h"

#include <set>

#include <gtest/gtest.h>

#include "robot/errors.h"
#include "tests/default_robot.h"
#include "tests/test_utils.h"

namespace vigil::control {
namespace {

class ObstacleSelectionTest : public ::testing::Test {
 protected:
  ObstacleSelectionTest() : model_(testing::DefaultRobotWithoutMeshes()), data_(model_) {
    robot::ForwardKinematics(model_, data_, model_.home);
    robot::ComputeSphereCentres(model_, data_);
    const int tip = model_.num_spheres() - 1;
    // One obstacle beside the flange, one beside the base, one far away.
    std::vector<fusion::ObstacleSphere> spheres = {
        {data_.p_WS.col(tip) + Eigen::Vector3d(0.3, 0, 0), 0.5f},
        {Eigen::Vector3d(0, 0.8, 0.2), 0.7f},
        {Eigen::Vector3d(5, 5, 1), 3.0f},
    };
    obstacles_ = std::make_unique<fusion::NearestObstacles>(spheres, 0.0866, 0.3);
  }

  robot::Model model_;
  robot::Data data_;
  std::unique_ptr<fusion::NearestObstacles> obstacles_;
};

TEST_F(ObstacleSelectionTest, CaseFourPairsEachSphereWithItsNearest) {
  const std::vector<ObstaclePair> pairs = SelectObstacles(ObstacleSelection::kCase4, model_, data_, *obstacles_);
  ASSERT_EQ(static_cast<int>(pairs.size()), model_.num_spheres());
  const std::vector<fusion::SpherePair> nearest = obstacles_->PerSphere(model_, data_);
  for (size_t i = 0; i < pairs.size(); ++i) {
    EXPECT_EQ(pairs[i].robot_sphere, static_cast<int>(i));
    EXPECT_EQ(pairs[i].p_O, obstacles_->obstacles()[nearest[i].obstacle].p_W);
    EXPECT_FLOAT_EQ(static_cast<float>(pairs[i].t_reach_s), nearest[i].t_reach_s);
    EXPECT_DOUBLE_EQ(pairs[i].r_O, 0.0866);
  }
}

TEST_F(ObstacleSelectionTest, CasesOneAndTwoPairEverySphereWithEveryLinkNearestObstacle) {
  std::set<int> link_nearest;
  for (const fusion::LinkPair& p : obstacles_->PerLink(model_, data_)) link_nearest.insert(p.obstacle);
  ASSERT_EQ(link_nearest.size(), 2u);  // the far obstacle is nobody's nearest
  const auto one = SelectObstacles(ObstacleSelection::kCase1, model_, data_, *obstacles_);
  const auto two = SelectObstacles(ObstacleSelection::kCase2, model_, data_, *obstacles_);
  ASSERT_EQ(one.size(), model_.num_spheres() * link_nearest.size());
  ASSERT_EQ(two.size(), one.size());
  for (size_t i = 0; i < one.size(); ++i) {
    EXPECT_EQ(one[i].t_reach_s, 0.0);  // case 1: no reachability pruning
    EXPECT_EQ(two[i].p_O, one[i].p_O);
    EXPECT_GT(two[i].t_reach_s, 0.4);  // case 2 keeps T_O for eq. (23)
  }
}

TEST_F(ObstacleSelectionTest, CaseThreeGivesEverySphereItsLinksNearest) {
  const auto three = SelectObstacles(ObstacleSelection::kCase3, model_, data_, *obstacles_);
  const auto link = obstacles_->PerLinkForAllSpheres(model_, data_);
  ASSERT_EQ(three.size(), link.size());
  for (size_t i = 0; i < three.size(); ++i) {
    EXPECT_EQ(three[i].p_O, obstacles_->obstacles()[link[i].obstacle].p_W);
  }
  // Spheres of one link share one obstacle.
  for (size_t i = 1; i < three.size(); ++i) {
    if (model_.spheres[three[i].robot_sphere].link == model_.spheres[three[i - 1].robot_sphere].link) {
      EXPECT_EQ(three[i].p_O, three[i - 1].p_O);
    }
  }
}

TEST_F(ObstacleSelectionTest, NoObstaclesNoPairsAndNamesParse) {
  const fusion::NearestObstacles none({}, 0.0866, 0.3);
  EXPECT_TRUE(SelectObstacles(ObstacleSelection::kCase1, model_, data_, none).empty());
  EXPECT_EQ(ParseObstacleSelection("case3"), ObstacleSelection::kCase3);
  EXPECT_EQ(ParseObstacleSelection("2"), ObstacleSelection::kCase2);
  VIGIL_EXPECT_THROWS_MESSAGE(ParseObstacleSelection("case5"), InputError, "case5");
}

}  // namespace
}  // namespace vigil::control
