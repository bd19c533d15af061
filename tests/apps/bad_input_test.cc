// The bad-input corpus: one case per class of hostile input found by the
// reliability review (crashes, hangs, giant allocations, silent wrong
// results, unclear messages). Each runs the `vigil` binary under a memory
// cap and a time limit and asserts its exit code, exactly one stderr line
// naming the file (or argument) and the problem, and that no signal ended
// it. The inputs are written here, small, from the embedded sample data.

#include <sys/stat.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <zlib.h>

#include "tests/perception/bag_writer.h"
#include "tests/test_utils.h"

namespace vigil {
namespace {

namespace fs = std::filesystem;

struct Output {
  int exit_code = -1;
  bool signalled = false;
  bool timed_out = false;
  std::string out, err;
};

// A laser-only rig and recording folder, for the manifest cases.
constexpr const char* kLaser =
    "  - {name: laser, type: laser_scanner, mount: base_link, xyz: [0.45, 0, 0.2], angle_min: -0.5,\n"
    "     angle_max: 0.5, angle_increment: 0.25, min_range: 0.05, max_range: 10}\n";

class BadInputTest : public ::testing::Test {
 protected:
  // Under 4 GB of address space and 120 s: a giant allocation fails and a
  // hang ends (timeout's exit 124), instead of taking the machine. Under
  // AddressSanitizer (which reserves terabytes of shadow memory, so no
  // ulimit -v) ASan caps each allocation at 4 GB instead.
  Output Run(const std::string& args) {
#if VIGIL_SANITIZED
    const std::string cap = "export ASAN_OPTIONS=detect_leaks=0:allocator_may_return_null=1:max_allocation_size_mb=4000; ";
#else
    const std::string cap = "ulimit -v 4000000; ";
#endif
    const std::string command = cap + "timeout 120 " + std::string(VIGIL_BINARY) + " " + args + " >" +
                                (dir_ / "stdout").string() + " 2>" + (dir_ / "stderr").string() + " </dev/null";
    const int status = std::system(("bash -c '" + command + "'").c_str());
    Output output;
    output.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    // bash reports a signalled child as 128 + signal.
    output.signalled = output.exit_code > 128 || !WIFEXITED(status);
    output.timed_out = output.exit_code == 124;
    output.out = testing::ReadFile(dir_ / "stdout");
    output.err = testing::ReadFile(dir_ / "stderr");
    return output;
  }

  void ExpectOneLineError(const std::string& args, int exit_code, const std::vector<std::string>& parts) {
    SCOPED_TRACE("vigil " + args);
    const Output output = Run(args);
    EXPECT_FALSE(output.signalled) << "signal; stderr: " << output.err;
    EXPECT_FALSE(output.timed_out) << "hang";
    EXPECT_EQ(output.exit_code, exit_code) << output.err;
    EXPECT_EQ(std::count(output.err.begin(), output.err.end(), '\n'), 1) << output.err;
    EXPECT_EQ(output.err.rfind("vigil: error: ", 0), 0u) << output.err;
    EXPECT_EQ(output.err.find("internal error"), std::string::npos) << output.err;
    for (const std::string& part : parts) {
      EXPECT_NE(output.err.find(part), std::string::npos) << output.err << "missing: " << part;
    }
  }

  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::string Write(const std::string& name, const std::string& text) const { return dir_.Write(name, text).string(); }

  // A scenario that differs from data/scenarios/paper_static_case1.yaml in one line.
  std::string Scenario(const std::string& name, const std::string& from, const std::string& to) const {
    std::string text = testing::ReadFile(VIGIL_DATA_DIR "/scenarios/paper_static_case1.yaml");
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at, from.size(), to);
    // Its relative paths, made absolute.
    for (const char* key : {"robot: ", "rig: ", "world: ", "controller: "}) {
      const size_t k = text.find(std::string("\n") + key);
      if (k == std::string::npos) continue;
      const size_t v = k + 1 + std::string(key).size();
      if (text[v] != '/') text.insert(v, std::string(VIGIL_DATA_DIR) + "/scenarios/");
    }
    return Write(name, text);
  }

  // A URDF of one link with this collision geometry.
  std::string Urdf(const std::string& name, const std::string& geometry) const {
    return Write(name, "<robot name=\"r\"><link name=\"base\"/><link name=\"tip\"><collision><geometry>" + geometry +
                           "</geometry></collision></link><joint name=\"j\" type=\"revolute\"><parent link=\"base\"/>"
                           "<child link=\"tip\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\" "
                           "effort=\"1\"/></joint></robot>");
  }

  // A robot YAML around that URDF, for `vigil robot check` (which loads
  // the meshes; fk does not).
  std::string Robot(const std::string& urdf) const {
    return Write(fs::path(urdf).stem().string() + ".yaml",
                 "name: r\nurdf: " + urdf + "\nend_effector: tip\nbase: fixed\nhome: {j: 0}\n"
                 "limits: {j: {velocity: 1, acceleration: 1}}\nspheres: {tip: [{centre: [0, 0, 0], radius: 0.1}]}\n");
  }

  testing::TempDir dir_;
};

// --- Crashes ---------------------------------------------------------------

// The sample PCDs leave a map with no obstacle and no free cell: an empty
// octree is written. Mutation: dropping the tree.size() guard in
// fusion/octree_export.cc's Fill (OctoMap's updateInnerOccupancy on an
// empty tree) ends in SIGSEGV.
TEST_F(BadInputTest, AnEmptyMapWritesAnEmptyOctree) {
  for (const char* pcd : {"five_people.pcd", "milk_cartoon_all_small_clorox.pcd"}) {
    SCOPED_TRACE(pcd);
    const Output output = Run(std::string("monitor ") + VIGIL_DATA_DIR "/recordings/" + pcd + " --out " + Path("m"));
    EXPECT_FALSE(output.signalled) << output.err;
    EXPECT_EQ(output.exit_code, 0) << output.err;
    EXPECT_TRUE(fs::is_regular_file(dir_ / "m" / "summary.json"));
    EXPECT_TRUE(fs::is_regular_file(dir_ / "m" / "last.bt"));
  }
}

TEST_F(BadInputTest, MonitorArgumentsOutOfRange) {
  const std::string bag = std::string(VIGIL_DATA_DIR) + "/recordings/hokuyo_demo.bag --out " + Path("m");
  ExpectOneLineError("monitor " + bag + " --resolution inf", 1, {"--resolution", "inf"});
  ExpectOneLineError("monitor " + bag + " --resolution 1e9", 1, {"--resolution", "1e+09"});
  ExpectOneLineError("monitor " + bag + " --close-range nan", 1, {"--close-range", "nan"});
  ExpectOneLineError("monitor " + bag + " --close-range -5", 1, {"--close-range", "-5"});
}

// A joint value 10⁶ km out is corrupt: skipped and counted where it is
// read. Mutation: without the ±10⁴ bound in RecordingReader::JointValueOk
// both are used: the base at 10⁶ km, where the float ray casting has no
// precision left.
TEST_F(BadInputTest, ACorruptJointValueIsSkippedAndCounted) {
  Write("huge/manifest.yaml", std::string("format: vigil-recording-1\nsensors:\n") + kLaser +
                                  "frames: {laser: laser.csv}\njoint_states: joints.csv\n");
  Write("huge/joints.csv", "stamp_s,base_x\n0.0,1e9\n0.4,0\n1.0,1e9\n");
  Write("huge/laser.csv", "0.5,1,1,1,1,1\n");
  const Output output = Run("monitor " + Path("huge") + " --out " + Path("m"));
  ASSERT_EQ(output.exit_code, 0) << output.err;
  const nlohmann::json summary = nlohmann::json::parse(testing::ReadFile(dir_ / "m" / "summary.json"));
  EXPECT_EQ(summary["joint_states"]["samples"], 1);
  EXPECT_EQ(summary["joint_states"]["skipped"]["joint value beyond ±10000 (m or rad)"], 2);
}

// /tf_static transforms are checked where they enter. Mutation: removing
// RequirePose / RequireQuaternion in the bag reader's ReadStaticTransforms
// lets the NaN reach Embree (an abort) and the others pass silently.
TEST_F(BadInputTest, NonFiniteOrDegenerateStaticTransforms) {
  const std::pair<testing::BadBag, const char*> cases[] = {
      {testing::BadBag::kNanTranslation, "translation (nan"},
      {testing::BadBag::kHugeTranslation, "beyond 100 km"},
      {testing::BadBag::kZeroQuaternion, "quaternion (0, 0, 0, 0) is zero"},
  };
  for (const auto& [kind, part] : cases) {
    const std::string bag = Path("tf.bag");
    testing::WriteBadBag(bag, kind);
    ExpectOneLineError("inspect " + bag, 1, {bag, "/tf_static 'base_link' → 'sensor'", part});
    ExpectOneLineError("monitor " + bag + " --out " + Path("m"), 1, {bag, "/tf_static", part});
  }
}

// 15 000 links in a chain: no recursion, no stack overflow (8 000 worked
// with the recursive walk, 15 000 crashed).
TEST_F(BadInputTest, ADeepUrdfChainLoads) {
  std::string urdf = "<robot name=\"deep\"><link name=\"l0\"/>";
  for (int i = 1; i < 15000; ++i) {
    const std::string n = std::to_string(i), p = std::to_string(i - 1);
    urdf += "<link name=\"l" + n + "\"/><joint name=\"j" + n + "\" type=\"fixed\"><parent link=\"l" + p +
            "\"/><child link=\"l" + n + "\"/><origin xyz=\"0 0 0.001\"/></joint>";
  }
  urdf += "<link name=\"tip\"/><joint name=\"last\" type=\"revolute\"><parent link=\"l14999\"/><child link=\"tip\"/>"
          "<axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"1\"/></joint></robot>";
  const std::string file = Write("deep.urdf", urdf);
  const Output output = Run("robot fk --urdf " + file + " --ee tip --q 0.5");
  EXPECT_FALSE(output.signalled) << output.err;
  EXPECT_EQ(output.exit_code, 0) << output.err;
  EXPECT_NE(output.out.find("14.99"), std::string::npos) << output.out;  // the tip at z = 14 999 · 1 mm
}

TEST_F(BadInputTest, ALinkReachedTwiceIsNamedAsSuch) {
  const std::string file = Write(
      "two.urdf",
      "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/><link name=\"c\"/>"
      "<joint name=\"ab\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>"
      "<joint name=\"ac\" type=\"fixed\"><parent link=\"a\"/><child link=\"c\"/></joint>"
      "<joint name=\"bc\" type=\"fixed\"><parent link=\"b\"/><child link=\"c\"/></joint></robot>");
  const Output output = Run("robot fk --urdf " + file + " --ee c");
  EXPECT_FALSE(output.signalled);
  EXPECT_NE(output.exit_code, 0);
  EXPECT_EQ(output.err.find("omni base"), std::string::npos) << output.err;
}

// --- Hangs and giant allocations -------------------------------------------

// Only regular files are read. Mutation: dropping RequireRegularFile in
// the folder reader's ReadRows makes /dev/urandom hang and /dev/zero read
// gigabytes; in OpenRecording, a FIFO .bag blocks in open().
TEST_F(BadInputTest, DevicesFifosAndFoldersAreNotRead) {
  Write("urandom/manifest.yaml",
        std::string("format: vigil-recording-1\nsensors:\n") + kLaser + "joint_states: /dev/urandom\n");
  ExpectOneLineError("inspect " + Path("urandom"), 1, {"manifest.yaml: joint_states: /dev/urandom", "not a regular file"});
  Write("zero/manifest.yaml", std::string("format: vigil-recording-1\nsensors:\n") + kLaser + "frames: {laser: /dev/zero}\n");
  ExpectOneLineError("inspect " + Path("zero"), 1, {"manifest.yaml: frames.laser: /dev/zero", "not a regular file"});
  Write("folder/manifest.yaml",
        std::string("format: vigil-recording-1\nsensors:\n") + kLaser + "frames: {laser: " + Path("") + "}\n");
  ExpectOneLineError("inspect " + Path("folder"), 1, {"frames.laser", "is a directory, not a file"});
  ASSERT_EQ(mkfifo(Path("fifo.bag").c_str(), 0600), 0);
  ExpectOneLineError("inspect " + Path("fifo.bag"), 1, {Path("fifo.bag"), "not a regular file"});
  ASSERT_EQ(mkfifo(Path("fifo.pcd").c_str(), 0600), 0);
  ExpectOneLineError("monitor " + Path("fifo.pcd") + " --out " + Path("m"), 1, {Path("fifo.pcd"), "not a regular file"});
  ExpectOneLineError("sim --out " + Path("o") + " " + Path(""), 1, {"is a directory, not a file"});
  ExpectOneLineError("sim --out " + Path("o") + " " + VIGIL_DATA_DIR, 1, {VIGIL_DATA_DIR, "is a directory, not a file"});
}

// Resource caps, checked before allocating. Mutation: removing the
// grid_cells check in the Monitor's constructor ends these in
// std::bad_alloc ("internal error") or an 8 GB allocation.
TEST_F(BadInputTest, GridsBeyondTheCellCap) {
  const std::string bag = std::string(VIGIL_DATA_DIR) + "/recordings/hokuyo_demo.bag --out " + Path("m");
  ExpectOneLineError("monitor " + bag + " --resolution 0.0051", 1, {"grid cells exceed the limit of 20000000", "grid_cells"});
  ExpectOneLineError("--limit grid_cells=100 monitor " + bag, 1, {"90000 grid cells exceed the limit of 100"});
  ExpectOneLineError("--limit grid_cells=x monitor " + bag, 1, {"--limit grid_cells=x", "not a whole number"});
  ExpectOneLineError("--limit cells=5 monitor " + bag, 1, {"unknown limit 'cells'"});
  ExpectOneLineError("sim --out " + Path("o") + " " + Scenario("fine.yaml", "resolution: 0.1", "resolution: 0.001"), 1,
                     {"fine.yaml", "resolution", "[0.01, 1]"});
  // 0.01 m passes the range; its grid passes the cap at 20 M cells (6 × 6
  // × 2.5 m: 900 000 × 10 = 9 M) unless the cap is lower.
  ExpectOneLineError("--limit grid_cells=1000000 sim --out " + Path("o") + " " + Scenario("c.yaml", "resolution: 0.1", "resolution: 0.01"), 1,
                     {"grid cells exceed the limit of 1000000"});
}

TEST_F(BadInputTest, CountsBeyondTheirCaps) {
  ExpectOneLineError("sim --out " + Path("o") + " " + Scenario("boxes.yaml", "name: ", "random: {boxes: 2000000000}\nname: "), 1,
                     {"boxes.yaml", "random.boxes", "2000000000"});
  const std::string controller = testing::ReadFile(VIGIL_DATA_DIR "/controllers/nmpc.yaml");
  std::string long_horizon = controller;
  const size_t np = long_horizon.find("Np:");
  ASSERT_NE(np, std::string::npos);
  long_horizon.replace(np, long_horizon.find('\n', np) - np, "Np: 100000");
  const std::string file = Write("np.yaml", long_horizon);
  ExpectOneLineError("sim --out " + Path("o") + " " + Scenario("np_scenario.yaml", "controller: ", "controller: " + file + "\n#"), 1,
                     {"np.yaml", "Np", "exceeds the limit of 1000"});
}

// Sensors: sizes and counts, from a sensor YAML or a recording's manifest.
// Mutation: removing ValidateSensor's image_pixels / scan_beams checks
// allocates 40 GB for the camera and 6 GB of beams.
TEST_F(BadInputTest, SensorsBeyondTheirCaps) {
  Write("cam/manifest.yaml",
        "format: vigil-recording-1\nsensors:\n  - {name: cam, type: depth_camera, mount: world, width: 100000, "
        "height: 100000, fx: 2, fy: 2, cx: 1.5, cy: 1.5, min_range: 0.2, max_range: 5}\n");
  ExpectOneLineError("inspect " + Path("cam"), 1, {"manifest.yaml", "sensors[0] 'cam'", "1e+10 pixels exceed"});
  Write("fine/manifest.yaml",
        "format: vigil-recording-1\nsensors:\n  - {name: l, type: laser_scanner, mount: world, angle_min: -3,"
        " angle_max: 3, angle_increment: 1e-9, min_range: 0.1, max_range: 5}\n");
  ExpectOneLineError("inspect " + Path("fine"), 1, {"manifest.yaml", "sensors[0] 'l'", "beams exceed the limit"});
}

// PCL sizes its buffer from the header before any check. Mutation:
// dropping CheckComplete's header scan allocates 40 GB (bad_alloc).
TEST_F(BadInputTest, APcdHeaderPromisingTenBillionPoints) {
  std::string pcd = testing::ReadFile(VIGIL_DATA_DIR "/recordings/five_people.pcd");
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
           {"WIDTH 640", "WIDTH 100000"}, {"HEIGHT 480", "HEIGHT 100000"}, {"POINTS 307200", "POINTS 10000000000"}}) {
    pcd.replace(pcd.find(from), from.size(), to);
  }
  const std::string file = Write("huge.pcd", pcd);
  ExpectOneLineError("monitor " + file + " --out " + Path("m"), 1, {file, "points (POINTS) exceed the limit"});
}

// A NaN vertex in a collision mesh (an ASCII STL). Mutation: dropping the
// finite check in LoadCollisionMesh lets the NaN into the sphere and BVH
// builds.
TEST_F(BadInputTest, ANonFiniteMeshVertex) {
  Write("nan.stl",
        "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex nan 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
        "endsolid s\n");
  const std::string urdf = Urdf("mesh.urdf", "<mesh filename=\"nan.stl\"/>");
  ExpectOneLineError("robot check " + Robot(urdf), 1, {"nan.stl", "is not finite"});
}

// An image whose header declares another size than the sensor's is
// skipped before it is decoded: a 4 × 4 PNG whose header says 30 000 ×
// 30 000 (1.8 GB decoded). A PNG with a corrupt body is a counted skip with
// nothing on stderr. Mutations: dropping the size check in ReadPng
// allocates 1.8 GB and fails on the missing rows ("unreadable image");
// decoding with OpenCV's imread (as before) prints "libpng error: ..." for
// the corrupt body.
TEST_F(BadInputTest, AnImageIsSizedBeforeItIsDecoded) {
  fs::create_directories(dir_ / "big" / "cam");
  std::vector<unsigned char> png;
  ASSERT_TRUE(cv::imencode(".png", cv::Mat(4, 4, CV_16UC1, cv::Scalar(1000)), png));
  // IHDR: length (8..11), "IHDR" (12..15), width (16..19), height (20..23),
  // then five bytes, then its CRC over type and data (29..32).
  for (const int at : {16, 20}) {
    const std::uint32_t size = 30000;
    for (int k = 0; k < 4; ++k) png[at + k] = static_cast<unsigned char>(size >> (24 - 8 * k));
  }
  const std::uint32_t crc = static_cast<std::uint32_t>(crc32(0, png.data() + 12, 17));
  for (int k = 0; k < 4; ++k) png[29 + k] = static_cast<unsigned char>(crc >> (24 - 8 * k));
  std::ofstream(dir_ / "big" / "cam" / "0.png", std::ios::binary).write(reinterpret_cast<const char*>(png.data()),
                                                                        static_cast<std::streamsize>(png.size()));
  std::vector<unsigned char> body;
  ASSERT_TRUE(cv::imencode(".png", cv::Mat(4, 4, CV_16UC1, cv::Scalar(1000)), body));
  const auto idat = std::search(body.begin(), body.end(), std::begin("IDAT"), std::end("IDAT") - 1);
  ASSERT_NE(idat, body.end());
  std::fill(idat + 6, idat + 12, 0xff);  // the compressed data, its CRC now wrong
  std::ofstream(dir_ / "big" / "cam" / "1.png", std::ios::binary).write(reinterpret_cast<const char*>(body.data()),
                                                                        static_cast<std::streamsize>(body.size()));
  Write("big/cam/index.csv", "0.1,0.png\n0.2,1.png\n");
  Write("big/manifest.yaml",
        "format: vigil-recording-1\nsensors:\n  - {name: cam, type: depth_camera, mount: world, width: 4, "
        "height: 4, fx: 2, fy: 2, cx: 1.5, cy: 1.5, min_range: 0.2, max_range: 5}\nframes: {cam: cam/index.csv}\n");
  const Output output = Run("inspect " + Path("big"));
  EXPECT_FALSE(output.signalled) << output.err;
  EXPECT_EQ(output.exit_code, 0) << output.err;
  EXPECT_EQ(output.err, "");
  const nlohmann::json summary = nlohmann::json::parse(output.out);
  EXPECT_EQ(summary["sensors"][0]["skipped"].value("size contradicts the intrinsics", 0), 1) << summary.dump();
  EXPECT_EQ(summary["sensors"][0]["skipped"].value("unreadable image", 0), 1) << summary.dump();
}

// Found by a hostile review: each crashed, hung or ended in an internal
// error. Mutations: dropping ValidateSensor's fx range (SIGSEGV in the ray
// caster), the hop count in CheckEndEffectorChain (an endless loop), the
// catch-all in the bag reader's constructor ("internal error: Buffer
// Overrun"), RequireOutputFolder in sim (an internal filesystem error).
TEST_F(BadInputTest, ReviewFindings) {
  std::string rig = testing::ReadFile(VIGIL_DATA_DIR "/sensors/omni_iiwa14_rig.yaml");
  rig.replace(rig.find("fx: 525.0"), 9, "fx: 1e10");
  const std::string rig_file = Write("fx.yaml", rig);
  ExpectOneLineError(std::string("audit ") + VIGIL_DATA_DIR + "/worlds/cell.yaml --steps 1 --rig " + rig_file, 1,
                     {rig_file, "'kinect_left': fx", "1e+10"});
  const std::string loop = Write("loop.urdf",
                                 "<robot name=\"r\"><link name=\"base\"/><link name=\"tip\"/><joint name=\"j1\" "
                                 "type=\"fixed\"><parent link=\"base\"/><child link=\"tip\"/></joint><joint "
                                 "name=\"j2\" type=\"fixed\"><parent link=\"tip\"/><child link=\"tip\"/></joint></robot>");
  ExpectOneLineError("robot fk --urdf " + loop + " --ee tip --base fixed", 1, {loop, "loops"});
  // The first LaserScan's ranges count (bytes 6562..6565) one past the data.
  std::string bag = testing::ReadFile(VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag");
  const std::uint32_t count = 682;
  bag.replace(6562, 4, reinterpret_cast<const char*>(&count), 4);
  const std::string bag_file = Write("overrun.bag", bag);
  ExpectOneLineError("inspect " + bag_file, 1, {bag_file, "does not deserialise"});
  ExpectOneLineError(std::string("sim ") + VIGIL_DATA_DIR + "/scenarios/paper_static_case1.yaml --out /dev/null", 1,
                     {"--out", "cannot create the output folder '/dev/null'"});
}

// --- Silent wrong results --------------------------------------------------

TEST_F(BadInputTest, ScenarioNumbersThatLeaveTheMonitoringBlindOrRunNoStep) {
  ExpectOneLineError("sim --out " + Path("o") + " " + Scenario("f1.yaml", "name: ", "floor_clearance: 1e12\nname: "), 1,
                     {"f1.yaml", "floor_clearance", "[-1, 1]"});
  ExpectOneLineError("sim --out " + Path("o") + " " + Scenario("f2.yaml", "name: ", "floor_clearance: -1e6\nname: "), 1, {"floor_clearance"});
  ExpectOneLineError("sim --out " + Path("o") + " " + Scenario("r.yaml", "resolution: 0.1", "resolution: 100"), 1, {"resolution", "100"});
  ExpectOneLineError("sim --out " + Path("o") + " " + Scenario("d1.yaml", "duration: 20.0", "duration: 1e300"), 1, {"d1.yaml", "duration"});
  ExpectOneLineError("sim --out " + Path("o") + " " + Scenario("d2.yaml", "duration: 20.0", "duration: 1e-9"), 1, {"d2.yaml", "duration"});
  ExpectOneLineError("sim --out " + Path("o") + " " + Scenario("b.yaml", "name: ", "random: {boxes: -5}\nname: "), 1, {"random.boxes", "-5"});
  // Ts = 1e-300 overflowed int(round(duration / Ts)) into 0 steps.
  std::string controller = testing::ReadFile(VIGIL_DATA_DIR "/controllers/nmpc.yaml");
  controller.replace(controller.find("Ts: 0.1"), 7, "Ts: 1e-300");
  const std::string ts = Write("ts.yaml", controller);
  ExpectOneLineError("sim --out " + Path("o") + " " + Scenario("ts_scenario.yaml", "controller: ", "controller: " + ts + "\n#"), 1,
                     {"ts.yaml", "Ts", "1e-300"});
}

// urdfdom drops geometry it cannot parse, with only a console message.
// Mutation: accepting the parse when capture.first_error() is set loses
// the NaN geometry without a word; dropping the scale check accepts 0.
TEST_F(BadInputTest, UrdfGeometryThatIsDroppedOrDegenerate) {
  Write("m.stl", "solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\n"
                 "endfacet\nendsolid s\n");
  ExpectOneLineError("robot check " + Robot(Urdf("a.urdf", "<sphere radius=\"nan\"/>")), 1, {"a.urdf"});
  ExpectOneLineError("robot check " + Robot(Urdf("b.urdf", "<mesh filename=\"m.stl\" scale=\"nan 1 1\"/>")), 1,
                     {"b.urdf"});
  ExpectOneLineError("robot check " + Robot(Urdf("c.urdf", "<mesh filename=\"m.stl\" scale=\"0 1 1\"/>")), 1,
                     {"c.urdf", "link 'tip'", "scale"});
  ExpectOneLineError("robot check " + Robot(Urdf("d.urdf", "<box size=\"-1 1 1\"/>")), 1,
                     {"d.urdf", "link 'tip'", "box size"});
}

// Discovered sensors pass the sensor YAML's checks (ValidateSensor): the
// topic is skipped with its reason, counted in the summary.
TEST_F(BadInputTest, DiscoveredSensorsAreChecked) {
  const std::pair<testing::BadBag, std::string> cases[] = {
      {testing::BadBag::kNanFocalLength, "/camera/depth/image_raw (no usable CameraInfo"},
      {testing::BadBag::kScanOfManyTurns, "/scan (no usable LaserScan"},
      {testing::BadBag::kRangeMinAboveMax, "/scan (no usable LaserScan"},
  };
  for (const auto& [kind, part] : cases) {
    SCOPED_TRACE(part);
    const std::string bag = Path("s.bag");
    testing::WriteBadBag(bag, kind);
    const Output output = Run("inspect " + bag);
    EXPECT_FALSE(output.signalled) << output.err;
    EXPECT_EQ(output.exit_code, 0) << output.err;
    EXPECT_NE(output.out.find(part), std::string::npos) << output.out;
    EXPECT_EQ(output.out.find("\"sensors\": [\n      {"), std::string::npos);
  }
  const std::string bag = Path("a.bag");
  testing::WriteBadBag(bag, testing::BadBag::kCollidingTopics);
  ExpectOneLineError("inspect " + bag, 1, {bag, "'/a/scan' and '/a_scan' both become sensor 'a_scan'"});
}

TEST_F(BadInputTest, SmallerSilentOnes) {
  // A repeated key: yaml-cpp keeps one of the two silently.
  ExpectOneLineError("sim --out " + Path("o") + " " + Scenario("dup.yaml", "duration: 20.0", "duration: 5\nduration: 6"), 1,
                     {"dup.yaml", "duration", "appears twice"});
}

// --- Unclear messages ------------------------------------------------------

TEST_F(BadInputTest, MessagesSayWhatIsWrong) {
  // FIELDS x y z z is not "no x, y, z fields".
  std::string pcd = testing::ReadFile(VIGIL_DATA_DIR "/recordings/five_people.pcd");
  pcd.replace(pcd.find("FIELDS x y z rgba"), 17, "FIELDS x y z z");
  const std::string file = Write("zz.pcd", pcd);
  ExpectOneLineError("monitor " + file + " --out " + Path("m"), 1, {file, "name x, y or z twice"});
  // A corrupt bag (a record's header length overwritten): Vigil's one
  // line, no rosbag console lines before it.
  std::string bag = testing::ReadFile(VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag");
  bag.resize(bag.size() / 2);
  bag.replace(13, 4, "\xff\xff\xff\x7f");
  const std::string corrupt = Write("corrupt.bag", bag);
  ExpectOneLineError("inspect " + corrupt, 1, {corrupt, "declares a header of 2147483647 bytes", "corrupt"});
}

// The README's example manifest mounts its sensors on base_link: inspect
// uses the default robot when none is given, as the README says.
TEST_F(BadInputTest, TheReadmeManifestInspectsWithoutARobot) {
  Write("readme/manifest.yaml", std::string("format: vigil-recording-1\nsensors:\n") + kLaser +
                                    "frames: {laser: laser.csv}\n");
  Write("readme/laser.csv", "0.5,1,1,1,1,1\n");
  const Output output = Run("inspect " + Path("readme"));
  EXPECT_EQ(output.exit_code, 0) << output.err;
  EXPECT_EQ(output.err, "");
}

// A LaserScan whose ranges count is a lie inside a normal-sized message: the
// length is checked against the bytes left before ROS allocates the array.
// (Found by fuzz_bag: 4.3 GB allocated.) Mutation: deserialising with ROS's
// own IStream (no BoundedIStream) allocates the 2³¹ floats first (under
// the 4 GB cap: "its allocation failed", not this message).
TEST_F(BadInputTest, ALyingArrayLengthAllocatesNothing) {
  const std::string path = Path("lie.bag");
  testing::WriteScanBag(path, {});
  std::string bag = testing::ReadFile(path);
  const std::vector<float> ranges = testing::ScanBagRanges(5);
  const size_t at = bag.find(std::string(reinterpret_cast<const char*>(ranges.data()), ranges.size() * 4));
  ASSERT_NE(at, std::string::npos);
  bag.replace(at - 4, 4, "\xff\xff\xff\x7f");  // the ranges' length field
  const std::string lie = Write("lie.bag", bag);
  ExpectOneLineError("inspect " + lie, 1, {lie, "an array declares 2147483647 elements, more than the"});
}

// Bags whose lengths or offsets lie, each the class of a fuzz_bag finding
// (eight files: rosbag_storage aborted in an assertion sizing a buffer, or
// followed an offset into garbage). CheckBagStructure refuses them before
// rosbag_storage opens the file. Mutation: CheckBagStructure returning
// true unchecked opens the two bags with wrong offsets without a word
// (exit 0, rosbag_storage following them into a chunk's middle).
TEST_F(BadInputTest, BagsWhoseLengthsOrOffsetsLie) {
  const std::string hokuyo = testing::ReadFile(VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag");
  const auto put64 = [](std::string& bag, size_t at, std::uint64_t value) {
    for (int i = 0; i < 8; ++i) bag[at + i] = static_cast<char>((value >> (8 * i)) & 0xff);
  };
  struct Case {
    const char* name;
    std::string bag;
    const char* message;
  };
  std::vector<Case> cases;
  {
    std::string bag = hokuyo;  // the bag header's first field loses its '='
    bag[bag.find("chunk_count=")] = 'X';
    bag[bag.find("Xhunk_count=") + 11] = 'X';
    cases.push_back({"field.bag", bag, "the record at byte 13 has a malformed header"});
  }
  {
    std::string bag = hokuyo;  // the first record inside the first chunk (at 4117 + 49)
    bag.replace(4166, 4, "\x00\xff\xff\x7f");
    cases.push_back({"inner.bag", bag, "the record at byte 4117 (a chunk) holds a record whose header overruns it"});
  }
  {
    std::string bag = hokuyo;  // the index position points inside the first chunk
    put64(bag, bag.find("index_pos=") + 10, 5000);
    cases.push_back({"index.bag", bag, "index position 5000 is not at a record"});
  }
  {
    std::string bag = hokuyo;  // a chunk info points inside the first chunk
    put64(bag, bag.find("chunk_pos=") + 10, 5000);
    cases.push_back({"chunkinfo.bag", bag, "a chunk info points at byte 5000, where no chunk starts"});
  }
  for (const Case& c : cases) {
    const std::string file = Write(c.name, c.bag);
    ExpectOneLineError("inspect " + file, 1, {file, c.message, "the bag is corrupt"});
  }
}

// What the fuzz harnesses found (fuzz/README.md), each now one clear line.
// - fuzz_pcd: a garbled SIZE line made PCL copy fields past each point
//   (AddressSanitizer: heap-buffer-overflow in pcl::fromPCLPointCloud2).
//   Mutation: without the field-fits-the-point check in CheckComplete this
//   reads out of bounds (the ASan build of this test reports it).
// - fuzz_folder: a sensor entry that is a string, not a map, made yaml-cpp
//   throw its own exception ("internal error"). Mutation: without the
//   IsMap check in YamlReader::Required.
TEST_F(BadInputTest, FuzzFindings) {
  const std::string pcd = Write("f.pcd", testing::ReadFile(VIGIL_TEST_DIR "/apps/fuzz_findings/pcd_field_overrun.pcd"));
  ExpectOneLineError("monitor " + pcd + " --out " + Path("m"), 1, {pcd, "field 'y' does not fit"});
  const std::string input = testing::ReadFile(VIGIL_TEST_DIR "/apps/fuzz_findings/folder_scalar_sensor.txt");
  const size_t cut = input.find("\n--8<--\n");
  ASSERT_NE(cut, std::string::npos);
  Write("rec/manifest.yaml", input.substr(0, cut));
  Write("rec/laser.csv", input.substr(cut + 8));
  ExpectOneLineError("inspect " + Path("rec"), 1, {"manifest.yaml:3", "expected a map with key 'name'"});
}

// ---------------------------------------------------------------------------
// Faults while running: each run keeps going, reports what happened in
// summary.json (and as a warning line), and loses no readable data.

class FaultTest : public BadInputTest {
 protected:
  // A folder recording of two 5-beam lasers, a and b, with rows
  // "stamp,1,1,1,1,1" at the given stamps, and joint states (base_x) at
  // `joints` stamps.
  std::string Folder(const std::string& name, const std::vector<double>& a, const std::vector<double>& b,
                     const std::vector<double>& joints) {
    std::string manifest = "format: vigil-recording-1\nsensors:\n";
    for (const char* n : {"a", "b"}) {
      manifest += std::string("  - {name: ") + n +
                  ", type: laser_scanner, mount: base_link, xyz: [0.45, 0, 0.2], angle_min: -0.5,\n"
                  "     angle_max: 0.5, angle_increment: 0.25, min_range: 0.05, max_range: 10}\n";
    }
    manifest += "frames: {a: a.csv, b: b.csv}\njoint_states: joints.csv\n";
    Write(name + "/manifest.yaml", manifest);
    const auto rows = [](const std::vector<double>& stamps, const char* values) {
      std::string text;
      for (double t : stamps) text += std::to_string(t) + values;
      return text;
    };
    Write(name + "/a.csv", rows(a, ",1,1,1,1,1\n"));
    Write(name + "/b.csv", rows(b, ",2,2,2,2,2\n"));
    Write(name + "/joints.csv", "stamp_s,base_x\n" + rows(joints, ",0.1\n"));
    return Path(name);
  }
  static std::vector<double> Stamps(double from, double to, double period) {
    std::vector<double> t;
    for (int k = 0; from + k * period < to - 1e-9; ++k) t.push_back(from + k * period);
    return t;
  }
  // At 25 cm: these tests are about the frames' timing, not the map, and
  // they also run under AddressSanitizer at -O0 (scripts/test).
  nlohmann::json Monitor(const std::string& folder, std::string* err = nullptr) {
    const Output output = Run("monitor " + folder + " --out " + Path("m") + " --resolution 0.25");
    EXPECT_FALSE(output.signalled) << output.err;
    EXPECT_EQ(output.exit_code, 0) << output.err;
    if (err) *err = output.err;
    return nlohmann::json::parse(testing::ReadFile(dir_ / "m" / "summary.json"));
  }
  static bool HasFault(const nlohmann::json& summary, const std::string& part) {
    for (const auto& f : summary["faults"]) {
      if (f.get<std::string>().find(part) != std::string::npos) return true;
    }
    return false;
  }
};

// Sensor b stops at 2 s of 4. Every frame is used; b is reported stopped,
// with how long it was silent. Mutation: dropping the "stopped" fault in
// monitor_command.cc fails the HasFault check.
TEST_F(FaultTest, ASensorThatStopsMidRun) {
  const std::string folder = Folder("stop", Stamps(0, 4, 0.1), Stamps(0, 2, 0.1), Stamps(0, 4.01, 0.01));
  std::string err;
  const nlohmann::json summary = Monitor(folder, &err);
  EXPECT_EQ(summary["steps"], 60);
  EXPECT_EQ(summary["sensors"][1]["frames"], 20);
  EXPECT_NEAR(summary["sensors"][1]["silent_at_end_s"].get<double>(), 2.1, 1e-6);
  EXPECT_TRUE(HasFault(summary, "sensor 'b' stopped: nothing after 1.9 s")) << summary["faults"];
  EXPECT_FALSE(HasFault(summary, "sensor 'a'")) << summary["faults"];
  EXPECT_NE(err.find("vigil: warning: sensor 'b' stopped"), std::string::npos) << err;
}

// Sensor a's clock jumps back an hour at 2 s. A folder's stamps are its
// only clock: the jump is told by the step back, and a's later frames are
// re-based to follow on by its period, so they keep their place in the
// merge and their joint states. Mutation: the old InTimeOrder (skip what
// goes back) drops a's last 20 frames as "time went backwards".
TEST_F(FaultTest, AClockThatJumpsBackAnHour) {
  std::vector<double> a = Stamps(0, 4, 0.1);
  for (double& t : a) {
    if (t > 1.95) t -= 3600;
  }
  const nlohmann::json summary = Monitor(Folder("back", a, Stamps(0, 4, 0.1), Stamps(0, 4.01, 0.01)));
  EXPECT_EQ(summary["steps"], 80);
  EXPECT_EQ(summary["sensors"][0]["frames"], 40);
  EXPECT_EQ(summary["sensors"][0]["clock_jumps"], 1);
  EXPECT_NEAR(summary["sensors"][0]["largest_clock_jump_s"].get<double>(), -3600.0, 1e-6);
  EXPECT_EQ(summary["sensors"][0]["frames_without_joint_state"], 0);
  EXPECT_EQ(summary["frames_with_held_joint_state"], 0);
  EXPECT_TRUE(HasFault(summary, "sensor 'a': its clock jumped 1 time(s)")) << summary["faults"];
}

// Sensor a's clock jumps forward an hour at 2 s. Without a second clock a
// folder cannot tell that from an hour's pause: the frames an hour on have
// no joint state within --max-joint-gap, so they are not used (the robot
// may have moved: the self-filter could erase what stands where it was),
// and that is counted and reported. (Bags, whose record time is a second
// clock, re-base a jump forward too: recording_test.cc.) Mutation: without
// the --max-joint-gap check the 20 frames are used with the last joint
// state (frames_without_joint_state 0).
TEST_F(FaultTest, AClockThatJumpsForwardAnHour) {
  std::vector<double> a = Stamps(0, 4, 0.1);
  for (double& t : a) {
    if (t > 1.95) t += 3600;
  }
  const nlohmann::json summary = Monitor(Folder("forward", a, Stamps(0, 4, 0.1), Stamps(0, 4.01, 0.01)));
  EXPECT_EQ(summary["sensors"][0]["frames"], 40);  // every frame read ...
  EXPECT_EQ(summary["sensors"][0]["frames_without_joint_state"], 20);  // ... 20 not placeable
  EXPECT_EQ(summary["steps"], 60);
  EXPECT_NEAR(summary["sensors"][0]["max_gap_s"].get<double>(), 3600.1, 1e-6);
  EXPECT_TRUE(HasFault(summary, "sensor 'a': 20 frame(s) not used: no joint state within 0.5 s")) << summary["faults"];
  EXPECT_TRUE(HasFault(summary, "sensor 'a': a gap of 3600.1 s")) << summary["faults"];
}

// Joint states at 3 Hz under 30 Hz frames: every frame is placed with the
// joint state interpolated at its stamp; only the frames after the last
// joint state hold it. Mutations: not waiting for the joint state after a
// frame (taking the latest) holds every frame; a --max-joint-gap of 0.1 s
// (under half the joint-state period) drops the frames between samples.
TEST_F(FaultTest, JointStatesAtATenthOfTheFrameRate) {
  const nlohmann::json summary =
      Monitor(Folder("slow", Stamps(0, 3, 1.0 / 30), Stamps(0, 3, 1.0 / 30), Stamps(0, 3, 1.0 / 3)));
  EXPECT_EQ(summary["steps"], 180);
  EXPECT_NEAR(summary["joint_states"]["median_period_s"].get<double>(), 1.0 / 3, 1e-6);
  EXPECT_EQ(summary["sensors"][0]["frames_without_joint_state"], 0);
  // The frames after the last joint state, at 2.667 s: 2.7 ... 2.967 s, per sensor.
  EXPECT_EQ(summary["frames_with_held_joint_state"], 18);
}

// A frame delivered twice (same stamp, same data) is used once and counted;
// a second frame at the same stamp that differs in one beam is kept (it may
// show what the first did not). Mutations: without the comparison in
// RecordingReader::Accept the duplicate is a step of its own (steps 22);
// comparing a sample of the rays (every 16th: beam 0 of 5) drops the
// differing frame too (steps 20).
TEST_F(FaultTest, AFrameArrivingTwice) {
  const std::string folder = Folder("twice", Stamps(0, 2, 0.1), {}, Stamps(0, 2.01, 0.01));
  std::string a = testing::ReadFile(fs::path(folder) / "a.csv");
  const std::string row = std::to_string(1.0) + ",1,1,1,1,1\n";
  a.insert(a.find(row) + row.size(), row);                                  // the same frame again
  a.insert(a.find(row) + 2 * row.size(), std::to_string(1.0) + ",1,1,3,1,1\n");  // same stamp, beam 2 differs
  Write("twice/a.csv", a);
  const nlohmann::json summary = Monitor(folder);
  EXPECT_EQ(summary["sensors"][0]["frames"], 21);
  EXPECT_EQ(summary["sensors"][0]["skipped"]["duplicate frame (same stamp and data as the one before)"], 1);
  EXPECT_EQ(summary["steps"], 21);
}

// A real bag (the embedded Hokuyo recording) cut off mid-chunk: monitor and
// inspect read every scan before the cut and report the cut. Mutation:
// rosbag_storage alone refuses the file (exit 1).
TEST_F(FaultTest, ABagCutOffMidMessage) {
  std::string bag = testing::ReadFile(VIGIL_DATA_DIR "/recordings/hokuyo_demo.bag");
  bag.resize(bag.size() * 6 / 10);
  const std::string cut = Write("cut.bag", bag);
  std::string err;
  const nlohmann::json summary = Monitor(cut, &err);
  // 360 scans of ~2.8 kB each after a 6 kB head: 60 % of the file holds 216 whole ones.
  EXPECT_EQ(summary["sensors"][0]["frames"], 216);
  EXPECT_NE(summary["recording_damage"].get<std::string>().find("the file ends at byte " + std::to_string(bag.size())),
            std::string::npos);
  EXPECT_TRUE(HasFault(summary, "recording: no index")) << summary["faults"];
  const Output inspect = Run("inspect " + cut);
  EXPECT_EQ(inspect.exit_code, 0) << inspect.err;
  EXPECT_EQ(nlohmann::json::parse(inspect.out)["sensors"][0]["frames"], 216);
}

// Bad stamps in a folder (one 3 s back, or 20 s ahead, in a steady 10 Hz
// stream) are skipped, not taken for a clock jump: re-basing on one
// shifted every later frame onto joint states 3 or 20 s off. Mutation:
// without MarkOutOfLine the later frames are re-based (a clock jump is
// reported, and after the forward glitch 30 frames land 20 s late).
TEST_F(FaultTest, OneStampOutOfLine) {
  struct Case {
    const char* what;
    double period;
    std::vector<int> rows;  // the rows whose stamps are off
    double by;
  };
  // A second review found the first and last rows, two rows in a row and a
  // slow sensor (neighbours 3 s apart) taken for jumps: the stream re-based
  // past its joint states (every frame lost). Mutations: an excursion of at
  // most one row fails "two"; no rule for the first row fails "first".
  const Case cases[] = {{"back", 0.1, {50}, -3.0},      {"ahead", 0.1, {50}, 20.0},
                        {"first", 0.1, {0}, 500.0},     {"last", 0.1, {79}, -7.0},
                        {"two", 0.1, {50, 51}, 490.0},  {"slow", 1.5, {7}, 90.0}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    std::vector<double> a = Stamps(0, 80 * c.period - 1e-6, c.period);
    for (const int row : c.rows) a[row] += c.by;
    const nlohmann::json summary = Monitor(Folder("glitch", a, {}, Stamps(0, 100 * c.period, 0.02)));
    const int bad = static_cast<int>(c.rows.size());
    EXPECT_EQ(summary["sensors"][0]["frames"], 80 - bad);
    EXPECT_EQ(summary["sensors"][0]["skipped"]["stamp out of line with its stream"], bad);
    EXPECT_EQ(summary["sensors"][0]["clock_jumps"], 0);
    EXPECT_EQ(summary["sensors"][0]["frames_without_joint_state"], 0);
    EXPECT_EQ(summary["steps"], 80 - bad);
  }
}

// Joint states that are all unusable (NaN stamps), in a recording that has
// a joint-state stream: no frame is placed at the home posture. Mutation:
// gating --max-joint-gap on a usable joint state having arrived (as first
// written) monitors all 20 frames at home.
TEST_F(FaultTest, JointStatesAllUnusable) {
  const std::string folder = Folder("jnan", Stamps(0, 2, 0.1), {}, {});
  Write("jnan/joints.csv", "stamp_s,base_x\nnan,0.1\nnan,0.2\n");
  ExpectOneLineError("monitor " + folder + " --out " + Path("m"), 1,
                     {"no usable frames", "none has a joint state within --max-joint-gap"});
  // Joint states that name none of the robot's joints (a misspelt header)
  // place nothing either. Mutation: adding such a sample to the track holds
  // every frame at home.
  std::string foo = "stamp_s,foo\n";
  for (double t : Stamps(0, 2.01, 0.01)) foo += std::to_string(t) + ",0.1\n";
  Write("jnan/joints.csv", foo);
  ExpectOneLineError("monitor " + folder + " --out " + Path("m"), 1,
                     {"no usable frames", "none has a joint state within --max-joint-gap"});
}

// Sensors that deliver frames and see nothing, and joint states for joints
// the robot lacks, are faults, not a quiet success. Mutation: dropping the
// `blind` check in monitor_command.cc leaves `faults` without them.
TEST_F(FaultTest, SensorsThatSeeNothingAndUnknownJoints) {
  const std::string folder = Folder("blind", Stamps(0, 2, 0.1), Stamps(0, 2, 0.1), Stamps(0, 2.01, 0.01));
  std::string a, b;
  for (double t : Stamps(0, 2, 0.1)) {
    a += std::to_string(t) + ",nan,nan,x,nan,nan\n";
    b += std::to_string(t) + ",0.01,0.01,0.01,0.01,0.01\n";  // under min_range: a covered lens
  }
  Write("blind/a.csv", a);
  Write("blind/b.csv", b);
  std::string joints = "stamp_s,base_x,basex\n";
  for (double t : Stamps(0, 2.01, 0.01)) joints += std::to_string(t) + ",0.1,0\n";
  Write("blind/joints.csv", joints);
  const nlohmann::json summary = Monitor(folder);
  EXPECT_TRUE(HasFault(summary, "sensor 'a': no return in any of its 20 frames (100 rays NaN, inf or unreadable"))
      << summary["faults"];
  EXPECT_TRUE(HasFault(summary, "sensor 'b': 100% of its rays read nearer than min_range")) << summary["faults"];
  EXPECT_TRUE(HasFault(summary, "joint states name joints the robot does not have (ignored): basex"))
      << summary["faults"];
  EXPECT_TRUE(HasFault(summary, "no joint state gives the robot's joint(s) base_y")) << summary["faults"];
}

// A name that is not UTF-8 (a joint in the CSV header) still gives a valid
// summary.json. Mutation: nlohmann's strict dump threw ("internal error")
// after the whole run and left summary.json empty.
TEST_F(FaultTest, NamesThatAreNotUtf8) {
  const std::string folder = Folder("utf8", Stamps(0, 1, 0.1), {}, {});
  std::string joints = "stamp_s,base_x,base_\xff\n";
  for (double t : Stamps(0, 1.01, 0.01)) joints += std::to_string(t) + ",0.1,0\n";
  Write("utf8/joints.csv", joints);
  const nlohmann::json summary = Monitor(folder);
  EXPECT_EQ(summary["steps"], 10);
}

// A laser whose clock runs 20 % fast (in a bag, against the record time):
// reported, although its frames are moved onto the joint states' clock.
// Found by the second review: the span was measured on the moved stamps,
// so the fault never fired. Mutation: measuring the span on the delivered
// stamps (first_stamp_s, last_stamp_s).
TEST_F(FaultTest, AClockRunningFast) {
  testing::ScanBag spec;
  spec.messages = 80;
  spec.joints = true;
  spec.scan_clock_rate = 1.2;
  const std::string bag = Path("fast.bag");
  testing::WriteScanBag(bag, spec);
  const nlohmann::json summary = Monitor(bag);
  EXPECT_TRUE(HasFault(summary, "sensor 'scan': its stamps span 9.48 s over 7.9 s of record time")) << summary["faults"];
}

}  // namespace
}  // namespace vigil
