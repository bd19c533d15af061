#include "perception/recording.h"

#include <cmath>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "perception/readers.h"
#include "robot/errors.h"
#include "robot/loader.h"
#include "tests/perception/bag_writer.h"
#include "tests/default_robot.h"
#include "tests/test_utils.h"

namespace vigil::perception {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

// Reads everything; returns the delivered frames.
std::vector<DepthFrame> ReadAll(RecordingReader& reader, std::vector<JointStateSample>* joints = nullptr) {
  std::vector<DepthFrame> frames;
  RecordedMessage m;
  while (reader.Next(m)) {
    if (m.kind == RecordedMessage::Kind::kFrame) frames.push_back(m.frame);
    if (m.kind == RecordedMessage::Kind::kJointState && joints) joints->push_back(m.joints);
  }
  return frames;
}

TEST(RecordingTest, ReadsTheRealHokuyoBag) {
  const auto reader = OpenRecording(VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag", nullptr);
  EXPECT_EQ(reader->format(), "rosbag");
  ASSERT_EQ(reader->rig().sensors.size(), 1u);
  const Sensor& laser = reader->rig().sensors[0];
  EXPECT_EQ(laser.type, SensorType::kLaserScanner);
  EXPECT_EQ(laser.topic, "/scan");
  EXPECT_EQ(laser.num_rays(), 681);
  EXPECT_NEAR(laser.scan.angle_min, -2.086, 1e-3);
  EXPECT_NEAR(laser.scan.angle_increment, 0.006136, 1e-6);
  const std::vector<DepthFrame> frames = ReadAll(*reader);
  ASSERT_EQ(frames.size(), 360u);
  for (const DepthFrame& f : frames) ASSERT_EQ(f.num_rays(), 681);
  const StreamStats& s = reader->stats().sensors[0];
  EXPECT_NEAR(s.last_stamp_s - s.first_stamp_s, 35.8, 0.1);
  EXPECT_GT(s.valid_rays, s.rays * 9 / 10);
  EXPECT_GE(s.min_value, 0.02);
  EXPECT_LE(s.max_value, 5.6);
}

// The PCL Kinect clouds: 640×480 with NaN holes, depth ranges as published.
TEST(RecordingTest, ReadsTheRealKinectClouds) {
  struct Case {
    const char* file;
    double min_z, max_z;
  };
  for (const Case c : {Case{"five_people.pcd", 1.7, 9.8}, Case{"milk_cartoon_all_small_clorox.pcd", 0.5, 2.07}}) {
    SCOPED_TRACE(c.file);
    const auto reader = OpenRecording(std::string(VIGIL_DATA_DIR "/recordings/") + c.file, nullptr);
    ASSERT_EQ(reader->rig().sensors.size(), 1u);
    const PinholeIntrinsics& k = reader->rig().sensors[0].camera;
    EXPECT_EQ(k.width, 640);
    EXPECT_EQ(k.height, 480);
    EXPECT_NEAR(k.fx, 525.0, 0.01);  // fitted from the points
    EXPECT_NEAR(k.fy, 525.0, 0.01);
    EXPECT_NEAR(k.cx, 319.5, 0.01);
    EXPECT_NEAR(k.cy, 239.5, 0.01);
    const std::vector<DepthFrame> frames = ReadAll(*reader);
    ASSERT_EQ(frames.size(), 1u);
    const StreamStats& s = reader->stats().sensors[0];
    EXPECT_EQ(s.rays, 640 * 480);
    EXPECT_GT(s.nan_or_inf, 10000);  // the holes
    EXPECT_GT(s.valid_rays, 200000);
    EXPECT_GE(s.min_value, c.min_z);
    EXPECT_LE(s.max_value, c.max_z);
  }
}

// With a sensor config, bag topics map to configured sensors and mounts.
TEST(RecordingTest, BagSensorsCanComeFromAConfig) {
  const TempDir dir;
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  const std::string laser =
      "sensors:\n  - {name: hokuyo, type: laser_scanner, topic: /scan, mount: base_link, xyz: [0.3, 0, 0.2],\n"
      "     angle_min: -2.0862138, angle_max: 2.0862138, angle_increment: 0.0061359233,\n"
      "     min_range: 0.02, max_range: 5.6}\n";
  RecordingOptions options;
  options.sensor_config = dir.Write("laser.yaml", laser);
  auto reader = OpenRecording(VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag", &model, options);
  ASSERT_EQ(reader->rig().sensors.size(), 1u);
  EXPECT_EQ(reader->rig().sensors[0].name, "hokuyo");
  EXPECT_EQ(reader->rig().sensors[0].mount_link, model.FindLink("base_link"));
  EXPECT_EQ(ReadAll(*reader).size(), 360u);

  // A config that disagrees with the data: every scan is skipped, and counted.
  options.sensor_config = dir.Write("wrong.yaml", testing::Replace(laser, "0.0061359233", "0.0122718466"));
  reader = OpenRecording(VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag", &model, options);
  EXPECT_EQ(ReadAll(*reader).size(), 0u);
  EXPECT_EQ(reader->stats().sensors[0].skipped.at("size contradicts the intrinsics"), 360);

  options.sensor_config = dir.Write("notopic.yaml", testing::Replace(laser, "topic: /scan, ", ""));
  VIGIL_EXPECT_THROWS_MESSAGE(OpenRecording(VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag", &model, options),
                              InputError, "notopic.yaml", "sensor 'hokuyo' needs a topic");
}

TEST(RecordingTest, BadPcdFilesAreInputErrors) {
  const TempDir dir;
  VIGIL_EXPECT_THROWS_MESSAGE(OpenRecording(dir.Write("junk.pcd", "not a cloud"), nullptr), InputError,
                              "junk.pcd", "cannot read the PCD file");
  const std::string flat =
      "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
      "WIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n0 0 1\n1 0 1\n";
  VIGIL_EXPECT_THROWS_MESSAGE(OpenRecording(dir.Write("flat.pcd", flat), nullptr), InputError,
                              "flat.pcd", "not an organised cloud");
  // Truncated: the header promises more points than follow.
  std::string truncated = testing::ReadFile(VIGIL_DATA_DIR "/recordings/five_people.pcd");
  truncated.resize(truncated.size() / 3);
  EXPECT_THROW(OpenRecording(dir.Write("cut.pcd", truncated), nullptr), InputError);
}

TEST(RecordingTest, BagMessagesAreConvertedSkippedAndCounted) {
  const TempDir dir;
  const std::string path = (dir / "test.bag").string();
  testing::WriteTestBag(path);
  const robot::Model model = testing::DefaultRobotWithoutMeshes();
  const auto reader = OpenRecording(path, &model);
  ASSERT_EQ(reader->rig().sensors.size(), 1u);
  const Sensor& camera = reader->rig().sensors[0];
  EXPECT_EQ(camera.name, "camera_depth_image_raw");
  EXPECT_EQ(camera.camera.width, 4);
  EXPECT_EQ(camera.camera.fx, 2.0);
  // Mounted through /tf_static on the robot's base_link.
  EXPECT_EQ(camera.mount_link, model.FindLink("base_link"));
  EXPECT_LT((camera.X_MS.translation() - Eigen::Vector3d(0.5, 0, 1.0)).norm(), 1e-12);

  std::vector<JointStateSample> joints;
  const std::vector<DepthFrame> frames = ReadAll(*reader, &joints);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_TRUE(std::isnan(frames[0].values[0]));  // the 0 mm pixel
  EXPECT_FLOAT_EQ(frames[0].values[1], 1.0f);
  EXPECT_FLOAT_EQ(frames[1].values[0], 2.0f);     // 32FC1 metres
  EXPECT_TRUE(std::isnan(frames[1].values[5]));
  EXPECT_FLOAT_EQ(frames[2].values[3], 1.5f);     // big-endian 16UC1
  ASSERT_EQ(joints.size(), 1u);
  EXPECT_EQ(joints[0].names[1], "iiwa_joint_2");
  EXPECT_DOUBLE_EQ(joints[0].positions[1], -0.2);

  const StreamStats& s = reader->stats().sensors[0];
  EXPECT_EQ(s.messages, 6);
  EXPECT_EQ(s.frames, 3);
  EXPECT_EQ(s.skipped.at("unsupported encoding 8UC1"), 1);
  EXPECT_EQ(s.skipped.at("size contradicts the intrinsics"), 1);
  EXPECT_EQ(s.skipped.at("time went backwards"), 1);
  EXPECT_EQ(s.zero, 1);
  EXPECT_EQ(s.nan_or_inf, 1);
  EXPECT_EQ(reader->stats().ignored_topics.at("/chatter"), 1);
}

// Whether `bytes` holds message k's ranges whole (as WriteScanBag wrote
// them): the truth of what a cut file still holds, found without parsing it.
bool HoldsScan(const std::string& bytes, int k) {
  const std::vector<float> ranges = testing::ScanBagRanges(k);
  const std::string pattern(reinterpret_cast<const char*>(ranges.data()), ranges.size() * sizeof(float));
  return bytes.find(pattern) != std::string::npos;
}

// A bag cut off mid-message (its index, written last, is gone) delivers
// every message whose record is complete before the cut, and says where it
// was cut. Truth: the cut file's bytes hold the delivered scans' ranges
// and not the next one's. Mutations: rosbag_storage alone (no record
// reader) refuses every cut bag; parsing a cut chunk only when whole
// delivers nothing here (one chunk holds every message); stopping at the
// first chunk loses the later ones (chunk_bytes = 2000).
TEST(RecordingTest, ACutBagDeliversEveryCompleteMessage) {
  const TempDir dir;
  for (const int chunk_bytes : {768 * 1024, 2000}) {
    testing::ScanBag spec;
    spec.messages = 60;
    spec.chunk_bytes = chunk_bytes;
    const fs::path whole = dir.path() / "whole.bag";
    testing::WriteScanBag(whole.string(), spec);
    const std::string bytes = testing::ReadFile(whole);
    for (const double fraction : {0.2, 0.5, 0.77, 0.97}) {
      SCOPED_TRACE("chunk " + std::to_string(chunk_bytes) + ", cut at " + std::to_string(fraction));
      const std::string cut = bytes.substr(0, static_cast<size_t>(fraction * bytes.size()));
      const auto reader = OpenRecording(dir.Write("cut.bag", cut), nullptr);
      const std::vector<DepthFrame> frames = ReadAll(*reader);
      const int k = static_cast<int>(frames.size());
      ASSERT_LE(k, spec.messages);  // (at 0.97 the cut may fall in the index, after the last)
      if (fraction >= 0.5) {
        ASSERT_GT(k, 0);  // (at 0.2 the cut may fall in the first scan)
      }
      for (int i = 0; i < k; ++i) {
        ASSERT_EQ(frames[i].values, testing::ScanBagRanges(i)) << i;
        EXPECT_NEAR(frames[i].stamp_s, 10001.0 + 0.1 * i, 1e-6);
      }
      if (k > 0) {
        EXPECT_TRUE(HoldsScan(cut, k - 1));
      }
      if (k < spec.messages) {
        EXPECT_FALSE(HoldsScan(cut, k)) << "message " << k << " is whole in the file but was not delivered";
      }
      EXPECT_NE(reader->stats().damage.find("cut.bag: the file ends at byte " + std::to_string(cut.size())),
                std::string::npos)
          << reader->stats().damage;
    }
  }
  // Cut inside the first record, or empty: nothing readable.
  const auto head = OpenRecording(dir.Write("head.bag", "#ROSBAG V2.0\nE"), nullptr);
  EXPECT_TRUE(ReadAll(*head).empty());
  EXPECT_NE(head->stats().damage.find("head.bag: the file ends at byte 14"), std::string::npos)
      << head->stats().damage;
  VIGIL_EXPECT_THROWS_MESSAGE(OpenRecording(dir.Write("empty.bag", ""), nullptr), InputError, "empty.bag");
}

// The real Hokuyo recording cut at 90 %: past its first chunk (278 scans)
// and that chunk's index records, which declare 20 bytes per entry where
// rosbag reads 12 (an early ROS writer). Every delivered scan equals the
// whole bag's. Mutation: walking index records by their declared length
// lands inside the second chunk ("the bag is corrupt", or no scan past
// 278).
TEST(RecordingTest, ACutRealBagIsReadAcrossItsChunks) {
  const TempDir dir;
  const auto whole = OpenRecording(VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag", nullptr);
  const std::vector<DepthFrame> all = ReadAll(*whole);
  ASSERT_EQ(all.size(), 360u);
  std::string bytes = testing::ReadFile(VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag");
  bytes.resize(bytes.size() * 9 / 10);
  const auto reader = OpenRecording(dir.Write("cut.bag", bytes), nullptr);
  const std::vector<DepthFrame> frames = ReadAll(*reader);
  ASSERT_GT(frames.size(), 278u);
  ASSERT_LT(frames.size(), 360u);
  for (size_t i = 0; i < frames.size(); ++i) {
    ASSERT_EQ(frames[i].stamp_s, all[i].stamp_s) << i;
    ASSERT_EQ(frames[i].values.size(), all[i].values.size()) << i;
    for (size_t r = 0; r < frames[i].values.size(); ++r) {
      const float a = frames[i].values[r], b = all[i].values[r];
      ASSERT_TRUE(a == b || (std::isnan(a) && std::isnan(b))) << i << " " << r;
    }
  }
}

// A laser whose clock runs 100 s ahead of the joint states' (both recorded
// together): its frames are delivered on the joint states' clock, so that
// each is placed with the posture of its own time. Mutation: without the
// cross-stream shift in InTimeOrder the frames keep their own stamps, 100 s
// after every joint state.
TEST(RecordingTest, ASensorClockAheadOfTheJointStatesIsMovedOntoTheirs) {
  const TempDir dir;
  testing::ScanBag spec;
  spec.messages = 40;
  spec.joints = true;
  spec.scan_clock_ahead_s = 100.0;
  const fs::path bag = dir.path() / "ahead.bag";
  testing::WriteScanBag(bag.string(), spec);
  const auto reader = OpenRecording(bag, nullptr);
  std::vector<JointStateSample> joints;
  const std::vector<DepthFrame> frames = ReadAll(*reader, &joints);
  ASSERT_EQ(frames.size(), 40u);
  ASSERT_EQ(joints.size(), 40u);
  // (Scan 0 may come before the first joint state, at the same record
  // time: with no joint-state clock yet it keeps its stamp, and the monitor
  // finds no joint state near it.)
  for (int k = 1; k < 40; ++k) {
    EXPECT_NEAR(joints[k].stamp_s, 10001.0 + 0.1 * k, 1e-6);
    EXPECT_NEAR(frames[k].stamp_s, joints[k].stamp_s, 1e-6) << k;
  }
  EXPECT_NEAR(reader->stats().sensors[0].clock_offset_s, -100.0, 1e-6);
  // In step (the same clock): nothing moved.
  spec.scan_clock_ahead_s = 0.0;
  testing::WriteScanBag(bag.string(), spec);
  const auto same = OpenRecording(bag, nullptr);
  ReadAll(*same);
  EXPECT_EQ(same->stats().sensors[0].clock_offset_s, 0.0);
}

// Compressed chunks: whole ones are read, a cut one is lost and counted.
// Mutation: parsing a cut compressed chunk as if uncompressed finds no
// record in it and loses it without a word (no "compressed chunk" in the
// damage line).
TEST(RecordingTest, ACutCompressedBagLosesOnlyTheCutChunk) {
  const TempDir dir;
  for (const char* compression : {"bz2", "lz4"}) {
    SCOPED_TRACE(compression);
    testing::ScanBag spec;
    spec.messages = 60;
    spec.compression = compression;
    spec.chunk_bytes = 4000;  // about 8 messages a chunk
    const fs::path whole = dir.path() / "whole.bag";
    testing::WriteScanBag(whole.string(), spec);
    const std::string bytes = testing::ReadFile(whole);
    const auto reader = OpenRecording(dir.Write("cut.bag", bytes.substr(0, bytes.size() * 6 / 10)), nullptr);
    const std::vector<DepthFrame> frames = ReadAll(*reader);
    ASSERT_GT(frames.size(), 8u);
    ASSERT_LT(frames.size(), 60u);
    for (size_t i = 0; i < frames.size(); ++i) ASSERT_EQ(frames[i].values, testing::ScanBagRanges(i)) << i;
    EXPECT_NE(reader->stats().damage.find("compressed chunk"), std::string::npos) << reader->stats().damage;
    // The whole bag, read by rosbag_storage through its index, has no damage.
    const auto full = OpenRecording(whole, nullptr);
    EXPECT_EQ(ReadAll(*full).size(), 60u);
    EXPECT_EQ(full->stats().damage, "");
  }
}

// A sensor's clock that jumps back or forward by an hour mid-run: every
// frame is still delivered, in order, re-based onto the record time
// (stamps keep their 10 000 s offset from it), and the jump is counted. A
// delivery stall (twenty messages recorded at once) is no jump. Mutations:
// the old InTimeOrder (skip what goes back) drops 30 frames of the jump
// back; ignoring the record time misses the jump forward; comparing the
// stamps' steps with the record time's steps calls the stall a jump.
TEST(RecordingTest, ASensorClockThatJumpsLosesNoFrame) {
  const TempDir dir;
  for (const double jump : {-3600.0, 3600.0, 0.0}) {
    SCOPED_TRACE(jump);
    testing::ScanBag spec;
    spec.messages = 60;
    spec.jump_at = 30;
    spec.jump_s = jump;
    if (jump == 0.0) {
      spec.stall_from = 10;  // twenty messages, up to 2 s late
      spec.stall_to = 30;
    }
    const fs::path bag = dir.path() / "jump.bag";
    testing::WriteScanBag(bag.string(), spec);
    const auto reader = OpenRecording(bag, nullptr);
    const std::vector<DepthFrame> frames = ReadAll(*reader);
    ASSERT_EQ(frames.size(), 60u);
    for (int i = 0; i < 60; ++i) {
      EXPECT_EQ(frames[i].values, testing::ScanBagRanges(i)) << i;
      EXPECT_NEAR(frames[i].stamp_s, 10001.0 + 0.1 * i, 1e-6) << i;
    }
    const StreamStats& s = reader->stats().sensors[0];
    EXPECT_EQ(s.clock_jumps, jump == 0.0 ? 0 : 1);
    EXPECT_NEAR(s.largest_clock_jump_s, jump, 1e-6);
    EXPECT_NEAR(s.median_period_s, 0.1, 1e-6);
  }
}

// A recording folder written by the test: a 4×3 camera with PNG and TIFF
// frames and a 5-beam laser, and joint states.
class FolderTest : public ::testing::Test {
 protected:
  void WriteFolder(const std::string& laser_rows, const std::string& frames_extra = "") {
    dir_.Write("rec/manifest.yaml", R"(format: vigil-recording-1
sensors:
  - {name: cam, type: depth_camera, mount: world, width: 4, height: 3, fx: 2, fy: 2, cx: 1.5, cy: 1,
     depth_scale: 0.001, min_range: 0.2, max_range: 5}
  - {name: laser, type: laser_scanner, mount: world, angle_min: -0.2, angle_max: 0.2,
     angle_increment: 0.1, min_range: 0.1, max_range: 10}
frames:
  cam: cam/index.csv
  laser: laser.csv
)" + frames_extra + "joint_states: joints.csv\n");
    std::filesystem::create_directories(dir_ / "rec/cam");
    cv::Mat mm(3, 4, CV_16UC1, cv::Scalar(1200));
    mm.at<std::uint16_t>(2, 3) = 0;
    cv::imwrite((dir_ / "rec/cam/000.png").string(), mm);
    cv::Mat metres(3, 4, CV_32FC1, cv::Scalar(2.5f));
    cv::imwrite((dir_ / "rec/cam/001.tiff").string(), metres);
    cv::Mat wrong(4, 4, CV_16UC1, cv::Scalar(1000));
    cv::imwrite((dir_ / "rec/cam/002.png").string(), wrong);
    cv::Mat gray(3, 4, CV_8UC1, cv::Scalar(10));
    cv::imwrite((dir_ / "rec/cam/003.png").string(), gray);
    dir_.Write("rec/cam/index.csv",
               "stamp_s,file\n0.0,000.png\n0.1,001.tiff\n0.2,002.png\n0.3,003.png\n0.25,000.png\n"
               "0.4,missing.png\n0.5,000.png\n");
    dir_.Write("rec/laser.csv", laser_rows);
    dir_.Write("rec/joints.csv", "stamp_s,iiwa_joint_1,iiwa_joint_2\n0.05,0.1,0.2\n0.15,0.3,nan\n");
  }
  TempDir dir_;
};

TEST_F(FolderTest, ReadsFramesScansAndJointsInTimeOrder) {
  WriteFolder("0.0,1.0,2.0,3.0,nan,-1\n0.1,1,1,1,1,0\n0.2,1,1\n");
  const auto reader = OpenRecording(dir_ / "rec", nullptr);
  EXPECT_EQ(reader->format(), "folder");
  std::vector<double> stamps;
  RecordedMessage m;
  std::vector<DepthFrame> cam, laser;
  int joints = 0;
  while (reader->Next(m)) {
    if (m.kind == RecordedMessage::Kind::kJointState) {
      ++joints;
      stamps.push_back(m.joints.stamp_s);
      continue;
    }
    stamps.push_back(m.frame.stamp_s);
    (m.frame.sensor == 0 ? cam : laser).push_back(m.frame);
  }
  EXPECT_TRUE(std::is_sorted(stamps.begin(), stamps.end()));
  ASSERT_EQ(cam.size(), 3u);  // 000.png, 001.tiff, and 000.png again at 0.5
  EXPECT_FLOAT_EQ(cam[0].values[0], 1.2f);
  EXPECT_TRUE(std::isnan(cam[0].values[11]));
  EXPECT_FLOAT_EQ(cam[1].values[4], 2.5f);
  ASSERT_EQ(laser.size(), 2u);
  EXPECT_FLOAT_EQ(laser[0].values[2], 3.0f);
  EXPECT_TRUE(std::isnan(laser[0].values[3]));
  EXPECT_TRUE(std::isnan(laser[0].values[4]));
  EXPECT_EQ(joints, 1);

  const RecordingStats& stats = reader->stats();
  const StreamStats& c = stats.sensors[0];
  EXPECT_EQ(c.messages, 7);
  EXPECT_EQ(c.skipped.at("size contradicts the intrinsics"), 1);
  EXPECT_EQ(c.skipped.at("unsupported encoding"), 1);
  EXPECT_EQ(c.skipped.at("time went backwards"), 1);
  EXPECT_EQ(c.skipped.at("unreadable image"), 1);
  EXPECT_EQ(c.zero, 2);
  const StreamStats& l = stats.sensors[1];
  EXPECT_EQ(l.skipped.at("malformed line"), 1);  // the truncated last row
  EXPECT_EQ(l.negative, 1);
  EXPECT_EQ(l.nan_or_inf, 1);
  EXPECT_EQ(l.zero, 1);
  EXPECT_EQ(stats.joint_states.skipped.at("non-finite joint value"), 1);
}

// Frames and joint states that share stamps: the joint state comes first,
// so that it applies to the frames of its stamp (README, recording rule).
// Fails if the merge took the frame streams first on a tie.
TEST_F(FolderTest, OnEqualStampsTheJointStateComesFirst) {
  WriteFolder("0.0,1,1,1,1,1\n0.1,1,1,1,1,1\n");
  dir_.Write("rec/joints.csv", "stamp_s,iiwa_joint_1\n0.0,0.1\n0.1,0.2\n");
  const auto reader = OpenRecording(dir_ / "rec", nullptr);
  RecordedMessage m;
  double joints_at = -1;  // the stamp of the latest joint state read
  int frames_checked = 0;
  while (reader->Next(m)) {
    if (m.kind == RecordedMessage::Kind::kJointState) {
      joints_at = m.joints.stamp_s;
    } else if (m.frame.stamp_s <= 0.1) {
      EXPECT_EQ(joints_at, m.frame.stamp_s) << "a frame at " << m.frame.stamp_s << " before its joint state";
      ++frames_checked;
    }
  }
  EXPECT_EQ(frames_checked, 4);  // camera and laser at 0.0 and 0.1
}

TEST_F(FolderTest, ManifestProblemsAreInputErrors) {
  WriteFolder("0.0,1,1,1,1,1\n", "  ghost: ghost.csv\n");
  VIGIL_EXPECT_THROWS_MESSAGE(OpenRecording(dir_ / "rec", nullptr), InputError, "manifest.yaml:",
                              "'ghost' is not a sensor of the manifest");
  VIGIL_EXPECT_THROWS_MESSAGE(OpenRecording(dir_ / "nowhere", nullptr), InputError, "nowhere",
                              "recording not found");
  std::filesystem::create_directories(dir_ / "empty");
  VIGIL_EXPECT_THROWS_MESSAGE(OpenRecording(dir_ / "empty", nullptr), InputError, "needs a manifest.yaml");
  VIGIL_EXPECT_THROWS_MESSAGE(OpenRecording(dir_.Write("x.mp4", ""), nullptr), InputError,
                              "unknown recording format");
}

}  // namespace
}  // namespace vigil::perception
