#include "fusion/fuse.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "kernels/distance_transform.h"
#include "robot/errors.h"

namespace vigil::fusion {

std::int64_t ObstacleMap::Count(CellState state) const {
  return std::count(states.begin(), states.end(), state);
}

std::vector<std::uint8_t> CloseRangeMask(const ReachabilityGrid& reach, double close_range_s) {
  std::vector<std::uint8_t> mask;
  reach.CloseRange(close_range_s, mask);
  return mask;
}

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr int kMaxSensors = 16;
using SensorBits = std::uint16_t;

// Runs body(first, stride, n) for every line of the grid along `axis`, in
// parallel over lines.
template <typename Body>
void ForEachLine(const kernels::VoxelGrid& grid, int axis, const Body& body) {
  const std::int64_t nx = grid.dims[0], ny = grid.dims[1];
  const std::int64_t strides[3] = {1, nx, nx * ny};
  const int a = axis == 0 ? 1 : 0, b = axis == 2 ? 1 : 2;  // the two other axes
  const std::int64_t na = grid.dims[a], nb = grid.dims[b];
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, na * nb, 64), [&](const tbb::blocked_range<std::int64_t>& r) {
    for (std::int64_t line = r.begin(); line < r.end(); ++line) {
      // Consecutive lines differ in the fastest other axis: neighbours in memory.
      const std::int64_t ia = line % na, ib = line / na;
      body(ia * strides[a] + ib * strides[b], strides[axis], grid.dims[axis]);
    }
  });
}

// Box erosion of a 0/1 mask by `radius` cells (a cube of 2·radius + 1),
// cells outside the grid counting as 0: separable running minima.
void ErodeBox(const kernels::VoxelGrid& grid, int radius, std::vector<std::uint8_t>& mask) {
  for (int axis = 0; axis < 3; ++axis) {
    ForEachLine(grid, axis, [&](std::int64_t first, std::int64_t stride, int n) {
      // A cell stays 1 when the run of 1s through it reaches `radius` each side.
      std::vector<std::uint8_t> line(n);
      for (int i = 0; i < n; ++i) line[i] = mask[first + i * stride];
      int run_start = 0;
      for (int i = 0; i <= n; ++i) {
        if (i < n && line[i]) continue;
        // [run_start, i) is a run of 1s; keep cells radius away from both ends.
        for (int c = run_start; c < i; ++c) {
          mask[first + c * stride] = (c - run_start >= radius) & (i - 1 - c >= radius);
        }
        run_start = i + 1;
      }
    });
  }
}

// Moves `field` onto `grid` at time now_s: cells new to the grid start at
// 0 (unknown), and every arrival time is re-based to now_s. Returns true
// when the field starts anew (none yet, another resolution, or time gone
// backwards): everything unknown.
bool MoveField(const kernels::VoxelGrid& grid, double now_s, ArrivalField& field) {
  const bool same_resolution = !field.empty() && field.grid.resolution_m == grid.resolution_m;
  if (!same_resolution || !(now_s >= field.time_s)) {
    field.grid = grid;
    field.time_s = now_s;
    field.arrival_s.assign(grid.num_cells(), 0.0f);
    return true;
  }
  if (field.grid.origin_W != grid.origin_W || field.grid.dims != grid.dims) {
    std::array<int, 3> offset;  // cell (i, j, k) of grid is cell (i, j, k) + offset of the old one
    for (int a = 0; a < 3; ++a) {
      offset[a] = static_cast<int>(std::lround((grid.origin_W[a] - field.grid.origin_W[a]) / grid.resolution_m));
    }
    std::vector<float> moved(grid.num_cells(), 0.0f);
    tbb::parallel_for(0, grid.dims[2], [&](int k) {
      for (int j = 0; j < grid.dims[1]; ++j) {
        for (int i = 0; i < grid.dims[0]; ++i) {
          const int oi = i + offset[0], oj = j + offset[1], ok = k + offset[2];
          if (field.grid.Contains(oi, oj, ok)) moved[grid.Index(i, j, k)] = field.arrival_s[field.grid.Index(oi, oj, ok)];
        }
      }
    });
    field.arrival_s = std::move(moved);
    field.grid = grid;
  }
  const float dt = static_cast<float>(now_s - field.time_s);
  field.time_s = now_s;
  if (dt == 0.0f) return false;
  float* __restrict a = field.arrival_s.data();
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, grid.num_cells(), 1 << 15),
                    [&](const tbb::blocked_range<std::int64_t>& r) {
    for (std::int64_t c = r.begin(); c < r.end(); ++c) a[c] = std::max(0.0f, a[c] - dt);
  });
  return false;
}

// Cells the robot's sphere model touches.
void MarkRobot(const robot::Model& model, const robot::Data& data, const kernels::VoxelGrid& grid,
               double margin_m, std::vector<std::uint8_t>& robot) {
  robot.assign(grid.num_cells(), 0);
  const double h = grid.half_diagonal_m();
  for (int s = 0; s < model.num_spheres(); ++s) {
    const Eigen::Vector3d c = data.p_WS.col(s);
    const double r = model.spheres[s].radius + margin_m;
    const int k0 = std::max(0, grid.Coordinate(c.z() - r, 2)), k1 = std::min(grid.dims[2] - 1, grid.Coordinate(c.z() + r, 2));
    const int j0 = std::max(0, grid.Coordinate(c.y() - r, 1)), j1 = std::min(grid.dims[1] - 1, grid.Coordinate(c.y() + r, 1));
    const int i0 = std::max(0, grid.Coordinate(c.x() - r, 0)), i1 = std::min(grid.dims[0] - 1, grid.Coordinate(c.x() + r, 0));
    for (int k = k0; k <= k1; ++k) {
      for (int j = j0; j <= j1; ++j) {
        for (int i = i0; i <= i1; ++i) {
          if ((grid.Centre(i, j, k) - c).norm() <= r + h) robot[grid.Index(i, j, k)] = 1;
        }
      }
    }
  }
}

// bits[c] |= bit where in[c] is `cls`. A function of its own, so that the
// compiler vectorises this one loop.
[[gnu::noinline]] void OrWhere(const std::uint8_t* __restrict in, int n, std::uint8_t cls_a, std::uint8_t cls_b,
                               SensorBits bit, SensorBits* __restrict bits) {
  for (int c = 0; c < n; ++c) bits[c] |= (in[c] == cls_a) | (in[c] == cls_b) ? bit : SensorBits{0};
}

}  // namespace

void BoxDistanceToSeeds(const kernels::VoxelGrid& grid, const std::vector<std::uint8_t>& seeds, bool open_sides,
                        std::vector<float>& distance_m) {
  const int nx = grid.dims[0], ny = grid.dims[1], nz = grid.dims[2];
  const std::int64_t row = nx, slab = static_cast<std::int64_t>(nx) * ny;
  VIGIL_DEMAND(static_cast<std::int64_t>(seeds.size()) == grid.num_cells(), "one seed flag per cell");
  // Dilated by one cell (a cube of 3), the grid's sides and top counting as
  // seeds: the centre distance to the dilated seeds is the box distance to
  // the seeds (tests/fusion/fuse_test.cc). Along x within rows, then along
  // y and z as ORs of whole rows (loops the compiler vectorises).
  std::vector<std::uint8_t> a(grid.num_cells()), b(grid.num_cells());
  tbb::parallel_for(0, nz, [&](int k) {
    for (int j = 0; j < ny; ++j) {
      const std::uint8_t* __restrict in = seeds.data() + k * slab + j * row;
      std::uint8_t* __restrict out = a.data() + k * slab + j * row;
      for (int i = 0; i < nx; ++i) {
        out[i] = in[i] | (i > 0 ? in[i - 1] : 0) | (i + 1 < nx ? in[i + 1] : 0);
      }
    }
  });
  tbb::parallel_for(0, nz, [&](int k) {
    for (int j = 0; j < ny; ++j) {
      const std::uint8_t* __restrict mid = a.data() + k * slab + j * row;
      const std::uint8_t* __restrict lo = j > 0 ? mid - row : mid;
      const std::uint8_t* __restrict hi = j + 1 < ny ? mid + row : mid;
      std::uint8_t* __restrict out = b.data() + k * slab + j * row;
      for (int i = 0; i < nx; ++i) out[i] = lo[i] | mid[i] | hi[i];
    }
  });
  distance_m.resize(grid.num_cells());
  tbb::parallel_for(0, nz, [&](int k) {
    for (int j = 0; j < ny; ++j) {
      const std::uint8_t* __restrict mid = b.data() + k * slab + j * row;
      const std::uint8_t* __restrict lo = k > 0 ? mid - slab : mid;
      const std::uint8_t* __restrict hi = k + 1 < nz ? mid + slab : mid;
      float* __restrict out = distance_m.data() + k * slab + j * row;
      const bool side_row = open_sides && (j == 0 || j == ny - 1 || k == nz - 1);
      for (int i = 0; i < nx; ++i) out[i] = (lo[i] | mid[i] | hi[i]) ? 0.0f : kInf;
      if (side_row) {
        std::fill(out, out + nx, 0.0f);
      } else if (open_sides) {
        out[0] = out[nx - 1] = 0.0f;
      }
    }
  });
  // The exact squared distance transform along x (rows, contiguous; the
  // input is 0 or +inf: two scans), then along y and z in batches of
  // kDistanceLanes neighbouring lines, which DistanceTransformLanes takes
  // together where the distances are short: each step of a batch reads one
  // contiguous run of lanes instead of one cache line per lane.
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, static_cast<std::int64_t>(ny) * nz, 16),
                    [&](const tbb::blocked_range<std::int64_t>& r) {
    for (std::int64_t line = r.begin(); line < r.end(); ++line) kernels::SeedDistance1d(distance_m.data() + line * row, nx);
  });
  constexpr int kLanes = kernels::kDistanceLanes;
  const auto batched = [&](int n, std::int64_t stride, std::int64_t num_groups, auto group_start) {
    tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, num_groups), [&](const tbb::blocked_range<std::int64_t>& r) {
      // Lanes past the grid's edge are 0: they never hold a window open or
      // send a batch to the envelope (DistanceTransformLanes).
      std::vector<float> batch(static_cast<size_t>(n) * kLanes), result(batch.size());
      kernels::DistanceLineScratch scratch;
      for (std::int64_t g = r.begin(); g < r.end(); ++g) {
        const auto [first, lanes] = group_start(g);
        if (lanes < kLanes) std::fill(batch.begin(), batch.end(), 0.0f);
        for (int t = 0; t < n; ++t) std::copy_n(distance_m.data() + first + t * stride, lanes, &batch[t * kLanes]);
        kernels::DistanceTransformLanes(batch.data(), result.data(), n, scratch);
        for (int t = 0; t < n; ++t) std::copy_n(&result[t * kLanes], lanes, distance_m.data() + first + t * stride);
      }
    });
  };
  const int groups_x = (nx + kLanes - 1) / kLanes;
  // Along y: per z slab, groups of kLanes consecutive x.
  batched(ny, row, static_cast<std::int64_t>(groups_x) * nz, [&](std::int64_t g) {
    const int gx = static_cast<int>(g % groups_x), k = static_cast<int>(g / groups_x);
    return std::pair<std::int64_t, int>(k * slab + gx * kLanes, std::min(kLanes, nx - gx * kLanes));
  });
  // Along z: per y row, groups of kLanes consecutive x.
  batched(nz, slab, static_cast<std::int64_t>(groups_x) * ny, [&](std::int64_t g) {
    const int gx = static_cast<int>(g % groups_x), j = static_cast<int>(g / groups_x);
    return std::pair<std::int64_t, int>(j * row + gx * kLanes, std::min(kLanes, nx - gx * kLanes));
  });
  const float r = static_cast<float>(grid.resolution_m);
  float* __restrict d = distance_m.data();
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, grid.num_cells(), 1 << 14),
                    [&](const tbb::blocked_range<std::int64_t>& range) {
    for (std::int64_t c = range.begin(); c < range.end(); ++c) d[c] = std::sqrt(d[c]) * r;
  });
}

void Fuse(const std::vector<SensorVolume>& volumes, const ReachabilityGrid& reach, const robot::Model& model,
          const robot::Data& data, double now_s, const FusionOptions& options, ObstacleMap& out,
          const std::vector<std::uint8_t>* close_mask) {
  ArrivalField none;
  Fuse(volumes, reach, model, data, now_s, options, none, out, close_mask);
}

void Fuse(const std::vector<SensorVolume>& volumes, const ReachabilityGrid& reach, const robot::Model& model,
          const robot::Data& data, double now_s, const FusionOptions& options, ArrivalField& field,
          ObstacleMap& out, const std::vector<std::uint8_t>* close_mask) {
  const kernels::VoxelGrid& grid = reach.grid();
  const std::int64_t num_cells = grid.num_cells();
  VIGIL_DEMAND(options.obstacle_speed_mps > 0, "fusion: obstacle_speed_mps must be positive");
  out.grid = grid;
  out.time_s = now_s;
  out.states.resize(num_cells);
  out.occupied.resize(num_cells);
  out.stale_sensors.clear();
  out.blinded_sensors.clear();
  std::vector<std::uint8_t> own_mask;
  if (!close_mask) {
    reach.CloseRange(options.close_range_s, own_mask);
    close_mask = &own_mask;
  }
  // When the field starts now (no history) and the options allow, what only
  // the robot hides is taken as free (the start-up check).
  const bool shadow_clear = MoveField(grid, now_s, field) && options.robot_shadow_clear_at_start;

  // The sensors that take part: a frame within max_age_s. Each frees cells
  // only where no sensor with a strictly newer frame sees an obstacle
  // (`newer`), and from an older frame only those deeper inside its free
  // region than an obstacle can have walked since (`erode`, whole cells).
  struct Used {
    const SensorVolume* volume;
    SensorBits newer = 0;
    int erode = 0;
  };
  std::vector<Used> used;
  for (const SensorVolume& v : volumes) {
    if (v.cells.empty() || !std::isfinite(v.stamp_s)) continue;  // no frame this step
    VIGIL_DEMAND(static_cast<std::int64_t>(v.cells.size()) == num_cells, "volumes over the fusion grid");
    const double age = std::abs(now_s - v.stamp_s);
    if (age > options.max_age_s) {
      out.stale_sensors.push_back(v.sensor);
      continue;
    }
    if (v.blinded) out.blinded_sensors.push_back(v.sensor);
    const double cells = options.obstacle_speed_mps * age / grid.resolution_m;
    used.push_back({&v, 0, static_cast<int>(std::ceil(cells - 1e-9))});
  }
  if (used.size() > static_cast<size_t>(kMaxSensors)) {
    throw InputError("fusion: at most " + std::to_string(kMaxSensors) + " sensors can be fused, found " +
                     std::to_string(used.size()));
  }
  for (size_t s = 0; s < used.size(); ++s) {
    for (size_t o = 0; o < used.size(); ++o) {
      if (used[o].volume->stamp_s > used[s].volume->stamp_s) used[s].newer |= static_cast<SensorBits>(1u << o);
    }
  }

  // The robot's volume proves free too, and so does the previous field,
  // unless an obstacle is seen there now.
  std::vector<std::uint8_t> robot;
  MarkRobot(model, data, grid, options.robot_margin_m, robot);
  // Per cell, one byte: proven free now (kKnown), obstacle evidence not
  // overridden (kObstacle), the robot's and no obstacle (kRobotHere), in the
  // close range (kClose); and per stale sensor its valid free cells (eroded
  // below, then merged).
  constexpr std::uint8_t kKnown = 1, kObstacle = 2, kRobotHere = 4, kClose = 8;
  std::vector<std::uint8_t> code(num_cells);
  std::vector<std::vector<std::uint8_t>> stale_free(used.size());
  for (size_t s = 0; s < used.size(); ++s) {
    if (used[s].erode > 0) stale_free[s].resize(num_cells);
  }
  const float* __restrict previous = field.arrival_s.data();
  const std::uint8_t* __restrict close = close_mask->data();
  constexpr std::int64_t kChunk = 4096;
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, (num_cells + kChunk - 1) / kChunk),
                    [&](const tbb::blocked_range<std::int64_t>& r) {
    alignas(64) SensorBits obstacle_bits[kChunk], free_bits[kChunk], overridden[kChunk], robot_bits[kChunk];
    alignas(64) std::uint8_t known[kChunk], obstacle[kChunk];
    for (std::int64_t chunk = r.begin(); chunk < r.end(); ++chunk) {
      const std::int64_t begin = chunk * kChunk;
      const int n = static_cast<int>(std::min(kChunk, num_cells - begin));
      std::fill(obstacle_bits, obstacle_bits + n, 0);
      std::fill(free_bits, free_bits + n, 0);
      std::fill(overridden, overridden + n, 0);
      std::fill(robot_bits, robot_bits + n, 0);
      for (size_t s = 0; s < used.size(); ++s) {
        const auto* cells = reinterpret_cast<const std::uint8_t*>(used[s].volume->cells.data()) + begin;
        const SensorBits bit = static_cast<SensorBits>(1u << s);
        OrWhere(cells, n, static_cast<std::uint8_t>(CellClass::kOccupied),
                static_cast<std::uint8_t>(CellClass::kOccludedByObstacle), bit, obstacle_bits);
        OrWhere(cells, n, static_cast<std::uint8_t>(CellClass::kFree), static_cast<std::uint8_t>(CellClass::kFree),
                bit, free_bits);
        if (shadow_clear) {
          OrWhere(cells, n, static_cast<std::uint8_t>(CellClass::kOccludedByRobot),
                  static_cast<std::uint8_t>(CellClass::kOccludedByRobot), bit, robot_bits);
        }
      }
      std::fill(known, known + n, 0);
      for (size_t s = 0; s < used.size(); ++s) {
        const SensorBits newer = used[s].newer;
        const SensorBits bit = static_cast<SensorBits>(1u << s);
        std::uint8_t* __restrict stale = used[s].erode > 0 ? stale_free[s].data() + begin : nullptr;
        for (int c = 0; c < n; ++c) {
          const std::uint8_t valid = ((free_bits[c] & bit) != 0) & ((obstacle_bits[c] & newer) == 0);
          overridden[c] |= valid;
          if (stale) {
            stale[c] = valid;
          } else {
            known[c] |= valid;
          }
        }
      }
      for (int c = 0; c < n; ++c) obstacle[c] = (obstacle_bits[c] != 0) & (overridden[c] == 0);
      // Measured (not only occluded): some sensor sees it occupied, in the
      // close range.
      std::uint8_t* __restrict occupied = out.occupied.data() + begin;
      for (int c = 0; c < n; ++c) occupied[c] = 0;
      for (size_t s = 0; s < used.size(); ++s) {
        const auto* cells = reinterpret_cast<const std::uint8_t*>(used[s].volume->cells.data()) + begin;
        for (int c = 0; c < n; ++c) occupied[c] |= (cells[c] == static_cast<std::uint8_t>(CellClass::kOccupied)) & obstacle[c];
      }
      const std::uint8_t* __restrict in = close + begin;
      const std::uint8_t* __restrict robot_p = robot.data() + begin;
      const float* __restrict previous_p = previous + begin;
      std::uint8_t* __restrict code_p = code.data() + begin;
      for (int c = 0; c < n; ++c) {
        occupied[c] &= in[c];
        // Start-up: hidden by the robot, and no obstacle seen.
        const std::uint8_t hidden = (robot_bits[c] != 0) & (obstacle_bits[c] == 0);
        const std::uint8_t o = obstacle[c];
        const std::uint8_t k = (known[c] | hidden | robot_p[c] | (previous_p[c] > 0.0f)) & (o ^ 1);
        code_p[c] = static_cast<std::uint8_t>(k | (o << 1) | ((robot_p[c] & (o ^ 1)) << 2) | (in[c] != 0 ? kClose : 0));
      }
    }
  });
  for (size_t s = 0; s < used.size(); ++s) {
    if (used[s].erode == 0) continue;
    ErodeBox(grid, used[s].erode, stale_free[s]);
    const std::uint8_t* __restrict valid = stale_free[s].data();
    std::uint8_t* __restrict code_p = code.data();
    tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, num_cells, 1 << 15),
                      [&](const tbb::blocked_range<std::int64_t>& r) {
      for (std::int64_t c = r.begin(); c < r.end(); ++c) code_p[c] |= valid[c] & ((code_p[c] & kObstacle) == 0);
    });
  }
  // T_A = max(T_A_prev, t + d(c, N) / v_h) where proven free, t elsewhere.
  // On blocks of f³ cells for grids finer than field_cell_m: a block is a
  // seed when any of its cells is, and its box distance to the nearest seed
  // block bounds every one of its cells' from below (their boxes lie inside
  // theirs): conservative by up to one block, for an f³ cheaper transform.
  // (f = 1: the cells themselves.)
  const int f = std::max(1, static_cast<int>(std::floor(options.field_cell_m / grid.resolution_m + 1e-9)));
  kernels::VoxelGrid blocks = grid;
  blocks.resolution_m = f * grid.resolution_m;
  for (int a = 0; a < 3; ++a) blocks.dims[a] = (grid.dims[a] + f - 1) / f;
  std::vector<int> block_of(grid.dims[0]);  // a cell's block along x (no division per cell)
  for (int i = 0; i < grid.dims[0]; ++i) block_of[i] = i / f;
  std::vector<std::uint8_t> seeds(blocks.num_cells(), 0);
  tbb::parallel_for(0, blocks.dims[2], [&](int kb) {
    // Locals: read through the captures, which the byte stores below may
    // alias, the sizes keep the loops from vectorising.
    const int nx = grid.dims[0], ny = grid.dims[1], nz = grid.dims[2];
    const int* const block_x = block_of.data();
    std::vector<std::uint8_t> unknown(nx);
    for (int k = kb * f; k < std::min(nz, (kb + 1) * f); ++k) {
      for (int j = 0; j < ny; ++j) {
        const std::uint8_t* __restrict code_row = code.data() + grid.Index(0, j, k);
        std::uint8_t* __restrict out = seeds.data() + blocks.Index(0, j / f, kb);
        std::uint8_t* __restrict u = unknown.data();
        for (int i = 0; i < nx; ++i) u[i] = (code_row[i] & kKnown) ^ 1;
        if (f == 1) {
          std::copy(u, u + nx, out);
        } else if (f == 2) {
          for (int i = 0; i + 1 < nx; i += 2) out[i / 2] |= u[i] | u[i + 1];
          if (nx % 2) out[nx / 2] |= u[nx - 1];
        } else {
          for (int i = 0; i < nx; ++i) out[block_x[i]] |= u[i];
        }
      }
    }
  });
  if (f > 1) {
    // A block reaching past the grid's high sides or top holds space
    // outside the grid, where an obstacle may be: a seed (else its distance
    // would be measured to the block grid's sides, up to f − 1 cells too far).
    tbb::parallel_for(0, blocks.dims[2], [&](int kb) {
      for (int jb = 0; jb < blocks.dims[1]; ++jb) {
        for (int ib = 0; ib < blocks.dims[0]; ++ib) {
          if ((ib + 1) * f > grid.dims[0] || (jb + 1) * f > grid.dims[1] || (kb + 1) * f > grid.dims[2]) {
            seeds[blocks.Index(ib, jb, kb)] = 1;
          }
        }
      }
    });
  }
  std::vector<float> distance;  // per block
  BoxDistanceToSeeds(blocks, seeds, /*open_sides=*/true, distance);

  const float inverse_speed = static_cast<float>(1.0 / options.obstacle_speed_mps);
  out.arrival_s.resize(num_cells);
  out.sphere_flags.resize(num_cells);
  // The spheres (FusionOptions::spheres): obstacle cells now; with kArrival
  // also unknown cells now, and free cells within the horizon (at T_A = t:
  // now).
  const bool arrival_spheres = options.spheres == ObstacleSpheres::kArrival;
  const float horizon = static_cast<float>(options.sphere_horizon_s);
  float* __restrict arrival = field.arrival_s.data();
  float* __restrict arrival_out = out.arrival_s.data();
  auto* __restrict state = reinterpret_cast<std::uint8_t*>(out.states.data());
  static_assert(static_cast<int>(CellState::kOutside) == 0 && static_cast<int>(CellState::kUnknown) == 1 &&
                static_cast<int>(CellState::kFree) == 2 && static_cast<int>(CellState::kObstacle) == 3 &&
                static_cast<int>(CellState::kRobot) == 4);
  // Per row: its cells' blocks' distances (through block_of), then the
  // cells in two loops of arithmetic selects that the compiler vectorises
  // (the field's values are finite: outside the grid counts as a seed).
  const std::uint8_t arrival_flag = arrival_spheres ? 1 : 0;
  tbb::parallel_for(tbb::blocked_range<int>(0, grid.dims[2]), [&](const tbb::blocked_range<int>& range) {
    // Locals: read through the lambda's captures, they keep the loops from
    // vectorising.
    const int nx = grid.dims[0];
    const int* __restrict block = block_of.data();
    const float inv = inverse_speed, hz = horizon;
    const std::uint8_t af = arrival_flag;
    std::vector<float> d_row(nx);
    for (int k = range.begin(); k < range.end(); ++k) {
      for (int j = 0; j < grid.dims[1]; ++j) {
        const std::int64_t first = grid.Index(0, j, k);
        const float* __restrict distance_row = distance.data() + blocks.Index(0, j / f, k / f);
        float* __restrict d = d_row.data();
        for (int i = 0; i < nx; ++i) d[i] = distance_row[block[i]] * inv;
        const std::uint8_t* __restrict code_row = code.data() + first;
        float* __restrict arrival_row = arrival + first;
        float* __restrict arrival_out_row = arrival_out + first;
        for (int i = 0; i < nx; ++i) {
          const std::uint8_t b = code_row[i];
          const float kn = static_cast<float>(b & kKnown), in = static_cast<float>((b & kClose) >> 3);
          const float a = arrival_row[i];
          const float t = kn * (a < d[i] ? d[i] : a);
          arrival_row[i] = t;
          arrival_out_row[i] = in * t;
        }
        std::uint8_t* __restrict state_row = state + first;
        std::uint8_t* __restrict flags_row = out.sphere_flags.data() + first;
        for (int i = 0; i < nx; ++i) {
          const std::uint8_t b = code_row[i];
          const std::uint8_t kn = b & kKnown, o = (b & kObstacle) >> 1, in = (b & kClose) >> 3,
                             robot_here = (b & kRobotHere) >> 2;
          // Robot (4) unless obstacle (3); else free (2) if known; else unknown (1).
          const std::uint8_t s = static_cast<std::uint8_t>(robot_here * 4 + (robot_here ^ 1) * (1 + kn + 2 * o - kn * o));
          state_row[i] = static_cast<std::uint8_t>(in * s);
          const std::uint8_t now = in & (o | (af & (s == 1)));
          const std::uint8_t soon = in & af & (s == 2) & (arrival_row[i] <= hz);
          flags_row[i] = static_cast<std::uint8_t>((now | soon) | ((now | (soon & (arrival_row[i] == 0.0f))) << 1));
        }
      }
    }
  });
}

}  // namespace vigil::fusion
