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
  ASSERT_TRUE(track.Add(3.0, q1));  // 1 m of base in 2 s: within its 1 m/s
  bool jump = true;
  const Eigen::VectorXd mid = *track.At(1.5, &jump);
  EXPECT_FALSE(jump);
  EXPECT_NEAR(mid[0], 0.25, 1e-12);
  EXPECT_NEAR(mid[3], 0.125, 1e-12);
  EXPECT_NEAR(mid[2], 3.0 + 0.25 * (2 * M_PI - 6.0), 1e-12);
  EXPECT_EQ(*track.At(3.0), q1);  // equal stamps: that joint state
  EXPECT_EQ(*track.At(1.0), q0);
  EXPECT_FALSE(track.At(3.2).has_value());  // after the newest: wait for the next
  EXPECT_FALSE(track.At(0.9).has_value());  // before the oldest
  EXPECT_EQ(*track.Nearest(0.9), q0);       // ... whose nearest is the oldest,
  EXPECT_EQ(*track.Nearest(3.2), q1);       // after the newest the newest
  EXPECT_FALSE(track.Add(2.05, q0));        // time going back: refused
  EXPECT_EQ(track.Latest()->first, 3.0);
}

// Two joint states further apart than the robot can move in their interval
// (a sparse stream, as the real Med7 recording's one reading per frame) are
// not interpolated: the nearer one holds. Fails if they were (the
// self-filter then places the arm up to half a jump away from both).
TEST(JointTrackTest, AJumpIsNotInterpolated) {
  const robot::Model model = robot::LoadRobot(VIGIL_DEFAULT_ROBOT);
  JointTrack track(model);
  Eigen::VectorXd q0 = model.home, q1 = model.home;
  q1[4] += 0.5;  // iiwa_joint_2: 0.5 rad in 0.1 s, 3.4 x its 1.48 rad/s
  q1[3] += 0.1;  // iiwa_joint_1: 1 rad/s, within its limit: motion
  ASSERT_TRUE(track.Add(1.0, q0));
  ASSERT_TRUE(track.Add(1.1, q1));
  bool jump = false;
  // Per joint (a review found the whole vector held when one joint jumped):
  // joint 2 holds the nearer sample, joint 1 interpolates.
  Eigen::VectorXd q = *track.At(1.02, &jump);
  EXPECT_TRUE(jump);
  EXPECT_EQ(q[4], q0[4]);
  EXPECT_NEAR(q[3], q0[3] + 0.02, 1e-12);
  q = *track.At(1.07, &jump);
  EXPECT_TRUE(jump);
  EXPECT_EQ(q[4], q1[4]);
  EXPECT_NEAR(q[3], q0[3] + 0.07, 1e-12);
  // Within 1.5 x the limit it is motion: interpolated.
  ASSERT_TRUE(track.Add(1.5, q0));  // 0.5 rad in 0.4 s: 1.25 rad/s
  EXPECT_NEAR((*track.At(1.3, &jump))[4], model.home[4] + 0.25, 1e-12);
  EXPECT_FALSE(jump);
  // Noise below the floor is never a jump, however close the stamps.
  Eigen::VectorXd noisy = q0;
  noisy[4] += 0.001;
  ASSERT_TRUE(track.Add(1.5 + 1e-9, noisy));
  EXPECT_TRUE(track.At(1.5 + 5e-10, &jump).has_value());
  EXPECT_FALSE(jump);
}

}  // namespace
}  // namespace vigil::perception
