#include "fusion/octree_export.h"

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>

#include <octomap/ColorOcTree.h>
#include <octomap/OcTree.h>

#include "robot/checks.h"
#include "robot/errors.h"

namespace vigil::fusion {

namespace {

template <typename Tree>
void Fill(const ObstacleMap& map, Tree& tree) {
  const kernels::VoxelGrid& grid = map.grid;
  for (std::int64_t c = 0; c < grid.num_cells(); ++c) {
    const CellState state = map.states[c];
    if (state != CellState::kObstacle && state != CellState::kFree) continue;
    const Eigen::Vector3d p = grid.Centre(c);
    const octomap::point3d point(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
    auto* node = tree.updateNode(point, state == CellState::kObstacle);
    if (!node) {
      throw InputError("octree: the map's cell at (" + FormatNumber(p.x()) + ", " + FormatNumber(p.y()) + ", " +
                       FormatNumber(p.z()) + ") m lies outside OctoMap's key range (±32768 cells: ±" +
                       FormatNumber(32768 * grid.resolution_m) + " m from the origin); the robot's joint state "
                       "puts its base that far out");
    }
    if constexpr (std::is_same_v<Tree, octomap::ColorOcTree>) {
      if (state == CellState::kObstacle) {
        if (map.occupied[c]) {
          node->setColor(220, 30, 30);  // occupied: red, as in the paper's Fig. 7
        } else {
          node->setColor(255, 170, 190);  // occluded: rose
        }
      }
    }
  }
  // A valid map may hold no obstacle and no free cell: an empty tree, which
  // OctoMap's updateInnerOccupancy dereferences (a null root).
  if (tree.size() > 0) tree.updateInnerOccupancy();
}

// Debian's OctoMap is built with its debug lines on: writeBinary prints
// " done." on stderr, under Vigil's own output. The write runs with
// stderr sent to /dev/null (OctoMap reports failure by its return value).
class QuietStderr {
 public:
  QuietStderr() {
    std::fflush(stderr);
    saved_ = ::dup(2);
    const int null = ::open("/dev/null", O_WRONLY);
    if (saved_ >= 0 && null >= 0) ::dup2(null, 2);
    if (null >= 0) ::close(null);
  }
  ~QuietStderr() {
    std::fflush(stderr);
    if (saved_ >= 0) {
      ::dup2(saved_, 2);
      ::close(saved_);
    }
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

 private:
  int saved_ = -1;
};

}  // namespace

void WriteOctree(const ObstacleMap& map, const std::filesystem::path& file) {
  const std::string ext = file.extension().string();
  bool ok = false;
  if (ext == ".ot") {
    octomap::ColorOcTree tree(map.grid.resolution_m);
    Fill(map, tree);
    ok = tree.write(file.string());
  } else if (ext == ".bt") {
    octomap::OcTree tree(map.grid.resolution_m);
    Fill(map, tree);
    const QuietStderr quiet;
    ok = tree.writeBinary(file.string());
  } else {
    throw InputError(file.string() + ": an octree file ends in .ot (with colours) or .bt");
  }
  if (!ok) throw InputError(file.string() + ": cannot write the octree");
}

void WriteCoverageOctree(const kernels::VoxelGrid& grid, const std::vector<std::uint8_t>& coverage,
                         const std::filesystem::path& file) {
  if (file.extension() != ".ot") throw InputError(file.string() + ": a coverage octree is a ColorOcTree (.ot)");
  octomap::ColorOcTree tree(grid.resolution_m);
  for (std::int64_t c = 0; c < grid.num_cells(); ++c) {
    if (coverage[c] == kNotMonitored) continue;
    const Eigen::Vector3d p = grid.Centre(c);
    auto* node = tree.updateNode(octomap::point3d(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                                  static_cast<float>(p.z())),
                                 true);
    if (!node) throw InputError(file.string() + ": a cell lies outside OctoMap's key range at this resolution");
    if (coverage[c] == 0) {
      node->setColor(220, 30, 30);
    } else if (coverage[c] == 1) {
      node->setColor(240, 200, 40);
    } else {
      node->setColor(40, 170, 60);
    }
  }
  if (tree.size() > 0) tree.updateInnerOccupancy();  // as in Fill: OctoMap crashes on an empty tree
  if (!tree.write(file.string())) throw InputError(file.string() + ": cannot write the octree");
}

}  // namespace vigil::fusion
