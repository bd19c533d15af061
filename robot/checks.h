#pragma once
/// @file
/// The one set of checks that every number, size and file goes through
/// where it enters Vigil (YAML, URDF, mesh, recording or command line), and
/// the resource caps checked before anything is allocated. Each check throws
/// an InputError whose single line names `where` (the file and field, or the
/// argument) and the problem.

#include <cstdint>
#include <filesystem>
#include <string>

#include <Eigen/Geometry>

namespace vigil {

/// Resource caps, generous for real rigs; `vigil --limit NAME=VALUE`
/// overrides one (README: "Limits").
struct ResourceLimits {
  std::int64_t grid_cells = 20'000'000;   ///< Cells of one monitoring grid (6 × 6 × 2.5 m at 2 cm: 11 M).
  std::int64_t image_pixels = 4096 * 4096;  ///< Pixels of one camera frame.
  std::int64_t scan_beams = 100'000;      ///< Beams of one laser scan (0.0036° over a full turn).
  std::int64_t horizon_steps = 1'000;     ///< NMPC / baseline prediction steps.
  std::int64_t spheres = 10'000;          ///< Spheres of a robot model.
  std::int64_t world_objects = 100'000;   ///< Boxes, cylinders and people of a world.
  std::int64_t sim_steps = 10'000'000;    ///< Control steps of one simulated run.
  std::int64_t message_bytes = 256 << 20;  ///< One recorded message, or one file read whole.
  std::int64_t urdf_links = 100'000;      ///< Links of a URDF.
};

/// The caps in force (one per process; the CLI sets them before any work).
ResourceLimits& Limits();

/// Sets one cap from "NAME=VALUE" (the names are ResourceLimits' fields).
void SetLimit(const std::string& assignment);

/// `count` ≤ the cap `limit` (named `limit_name` in the message), else
/// "<where>: <count> <what> exceed the limit of <limit> (--limit
/// <limit_name>=...)".
void RequireWithinLimit(double count, std::int64_t limit, const char* limit_name, const std::string& what,
                        const std::string& where);

/// A regular file (RequireRegularFile) small enough to read whole: within
/// the message_bytes cap (YAML, URDF and CSV files).
void RequireFileToReadWhole(const std::filesystem::path& file);

/// A number as a message shows it (6 significant digits: "0.0051", "1e+09").
std::string FormatNumber(double value);

/// A regular file that exists: not missing, not a directory, FIFO, socket
/// or device (those would hang or stream forever).
void RequireRegularFile(const std::filesystem::path& file);

/// Creates `folder` (and its parents) for output, or names why it cannot:
/// an existing file in the way, an empty path, no permission.
void RequireOutputFolder(const std::filesystem::path& folder, const std::string& where);

/// `value` is finite: "<where>: must be finite, got <value>".
double RequireFinite(double value, const std::string& where);
/// `value` is finite and > 0.
double RequirePositive(double value, const std::string& where);
/// `value` is finite and ≥ 0.
double RequireNonNegative(double value, const std::string& where);
/// `value` is finite and in [lo, hi].
double RequireInRange(double value, double lo, double hi, const std::string& where);

/// A rigid transform: a finite translation within 100 km of the origin and a
/// finite rotation (orthonormal to 1e-6, determinant +1).
void RequirePose(const Eigen::Isometry3d& X, const std::string& where);

/// A quaternion (w, x, y, z) that can be normalised: finite, norm > 1e-9.
void RequireQuaternion(double w, double x, double y, double z, const std::string& where);

}  // namespace vigil
