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
// gets it. Fails if a frame were placed with the joint states read so far
// (the real recording: the arm filtered at the previous frame's
// pose), or interpolated towards a later joint state.
TEST_F(FrameSyncTest, OnEqualStampsTheJointStateApplies) {
  Add(Joints(0.0, 0.0));
  Add(Frame(1.0));   // read first ...
  EXPECT_TRUE(stamps_.empty());  // ... it waits
  Add(Joints(1.0, 0.4));  // its stamp's joint state (0.4 rad in 1 s: motion)
  ASSERT_EQ(stamps_.size(), 1u);
  EXPECT_DOUBLE_EQ(joint_1_[0], 0.4);
  Add(Joints(2.0, 0.8));
  Add(Frame(2.0));  // read after its joint state
  Add(Frame(1.5));  // between two: interpolated
  sync_.Finish();
  ASSERT_EQ(stamps_.size(), 3u);
  EXPECT_DOUBLE_EQ(joint_1_[1], 0.8);
  EXPECT_DOUBLE_EQ(stamps_[2], 1.5);
  EXPECT_NEAR(joint_1_[2], 0.6, 1e-12);
  EXPECT_EQ(sync_.held_frames(), 0);
  EXPECT_EQ(sync_.unknown_joints().at("a_finger"), 3);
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
