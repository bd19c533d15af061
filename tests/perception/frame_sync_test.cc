#include "perception/frame_sync.h"

#include <gtest/gtest.h>

#include "robot/loader.h"

namespace vigil::perception {
namespace {

RecordedMessage Frame(double stamp_s) {
  RecordedMessage m;
  m.kind = RecordedMessage::Kind::kFrame;
  m.frame.sensor = 0;
  m.frame.stamp_s = stamp_s;
  return m;
}

RecordedMessage Joints(double stamp_s, double joint_1) {
  RecordedMessage m;
  m.kind = RecordedMessage::Kind::kJointState;
  m.joints.stamp_s = stamp_s;
  m.joints.names = {"iiwa_joint_1", "a_finger"};
  m.joints.positions = {joint_1, 0.0};
  return m;
}

class FrameSyncTest : public ::testing::Test {
 protected:
  FrameSyncTest()
      : model_(robot::LoadRobot(VIGIL_DEFAULT_ROBOT, {false})),
        sync_(model_, true, 0.5, [this](DepthFrame frame, const Eigen::VectorXd& q) {
          stamps_.push_back(frame.stamp_s);
          joint_1_.push_back(q[3]);
        }) {}
  void Add(RecordedMessage m) { sync_.Add(m); }

  robot::Model model_;
  FrameSync sync_;
  std::vector<double> stamps_, joint_1_;
};

// A frame read before the joint state of its own stamp waits for it, and
// gets it; it waits on until a later joint state shows that no more of its
// stamp come. Fails if a frame were placed with the joint states read so
// far (the real recording: the arm filtered at the previous
// frame's pose), with only the first message of its stamp, or
// interpolated towards a later joint state.
TEST_F(FrameSyncTest, OnEqualStampsTheJointStateApplies) {
  Add(Joints(0.0, 0.0));
  Add(Frame(1.0));   // read first ...
  Add(Joints(1.0, 0.3));  // its stamp's joint state, in two messages:
  RecordedMessage base = Joints(1.0, 0.4);  // (0.4 rad in 1 s: motion)
  base.joints.names = {"iiwa_joint_1"};
  base.joints.positions = {0.4};
  Add(base);
  EXPECT_TRUE(stamps_.empty());  // ... it waits for a later one
  Add(Joints(2.0, 0.8));
  ASSERT_EQ(stamps_.size(), 1u);
  EXPECT_DOUBLE_EQ(joint_1_[0], 0.4);  // the last message of its stamp
  Add(Frame(2.0));  // read after its joint state
  Add(Frame(1.5));  // between two: interpolated
  sync_.Finish();
  ASSERT_EQ(stamps_.size(), 3u);
  EXPECT_DOUBLE_EQ(stamps_[1], 1.5);
  EXPECT_NEAR(joint_1_[1], 0.6, 1e-12);
  EXPECT_DOUBLE_EQ(joint_1_[2], 0.8);
  EXPECT_EQ(sync_.held_frames(), 0);  // the last frame: at the end, its own stamp's
  EXPECT_EQ(sync_.unknown_joints().at("a_finger"), 3);
}

// A joint whose driver stopped: its last value is 3 s old while the others
// go on at 100 Hz. Found by a review: the frames were placed with the old
// value, and nothing was counted. Fails if only the stream's freshness
// were checked.
TEST_F(FrameSyncTest, AFrameWithAStaleJointIsNotPlaced) {
  RecordedMessage all = Joints(0.0, 0.0);
  all.joints.names = {"base_x", "iiwa_joint_1"};
  all.joints.positions = {1.0, 0.0};
  Add(all);
  for (int k = 1; k <= 300; ++k) {
    RecordedMessage arm = Joints(0.01 * k, 0.0);
    arm.joints.names = {"iiwa_joint_1"};
    arm.joints.positions = {0.0};
    Add(arm);
    if (k % 10 == 5) Add(Frame(0.01 * k));
  }
  sync_.Finish();
  // Frames up to 0.5 s after the base's last state are placed, later not.
  for (const double t : stamps_) EXPECT_LE(t, 0.5 + 1e-9);
  EXPECT_EQ(stamps_.size(), 5u);  // 0.05 ... 0.45
  EXPECT_EQ(sync_.stale_joint_frames(), 25);
  EXPECT_EQ(sync_.unplaced_frames().at(0), 25);
}

// A frame with no joint state within max_joint_gap_s is not delivered.
TEST_F(FrameSyncTest, AFrameFarFromEveryJointStateIsNotPlaced) {
  Add(Joints(0.0, 0.0));
  Add(Frame(3.0));
  sync_.Finish();
  EXPECT_TRUE(stamps_.empty());
  EXPECT_EQ(sync_.unplaced_frames().at(0), 1);
}

}  // namespace
}  // namespace vigil::perception
