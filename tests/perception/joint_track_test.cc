#include "perception/joint_track.h"

#include <gtest/gtest.h>

#include "robot/loader.h"

namespace vigil::perception {
namespace {

// The joint state at a frame's stamp (the stamp rule). Catches: the latest
// joint state used for an earlier frame (also one older than every sample), a frame and a joint state of one
// stamp taken in the wrong order, and a continuous base yaw interpolated
// the long way round (a 2π swing of the platform in the self-filter).
TEST(JointTrackTest, InterpolatesAtTheStamp) {
  const robot::Model model = robot::LoadRobot(VIGIL_DEFAULT_ROBOT);
  JointTrack track(model);
  Eigen::VectorXd q0 = model.home, q1 = model.home;
  q1[0] = 1.0;    // base_x [m]
  q1[3] = 0.5;    // iiwa_joint_1 [rad]
  q0[2] = 3.0;    // base_yaw, continuous: 3.0 → −3.0 is 0.28 rad the short way
  q1[2] = -3.0;
  EXPECT_FALSE(track.At(0.0).has_value());
  EXPECT_FALSE(track.Nearest(0.0).has_value());
  ASSERT_TRUE(track.Add(1.0, q0));
  ASSERT_TRUE(track.Add(1.1, q1));
  const Eigen::VectorXd mid = *track.At(1.025);
  EXPECT_NEAR(mid[0], 0.25, 1e-12);
  EXPECT_NEAR(mid[3], 0.125, 1e-12);
  EXPECT_NEAR(mid[2], 3.0 + 0.25 * (2 * M_PI - 6.0), 1e-12);
  EXPECT_EQ(*track.At(1.1), q1);  // equal stamps: that joint state
  EXPECT_EQ(*track.At(1.0), q0);
  EXPECT_FALSE(track.At(1.2).has_value());  // after the newest: wait for the next
  EXPECT_FALSE(track.At(0.9).has_value());  // before the oldest
  EXPECT_EQ(*track.Nearest(0.9), q0);       // ... whose nearest is the oldest,
  EXPECT_EQ(*track.Nearest(1.2), q1);       // after the newest the newest
  EXPECT_FALSE(track.Add(1.05, q0));        // time going back: refused
  EXPECT_EQ(track.Latest()->first, 1.1);
}

}  // namespace
}  // namespace vigil::perception
