#include "robot/checks.h"

#include <cmath>
#include <sstream>

#include "robot/errors.h"

namespace vigil {

std::string FormatNumber(double value) {
  std::ostringstream text;
  text.precision(6);
  text << value;
  return text.str();
}

ResourceLimits& Limits() {
  static ResourceLimits limits;
  return limits;
}

void SetLimit(const std::string& assignment) {
  const size_t eq = assignment.find('=');
  const std::string name = assignment.substr(0, eq);
  const std::string where = "--limit " + assignment;
  if (eq == std::string::npos) throw InputError(where + ": expected NAME=VALUE");
  std::int64_t value = 0;
  try {
    size_t used = 0;
    value = std::stoll(assignment.substr(eq + 1), &used);
    if (used != assignment.size() - eq - 1) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    throw InputError(where + ": the value is not a whole number");
  }
  if (value <= 0) throw InputError(where + ": the value must be positive");
  ResourceLimits& l = Limits();
  std::int64_t* field = name == "grid_cells"      ? &l.grid_cells
                        : name == "image_pixels"  ? &l.image_pixels
                        : name == "scan_beams"    ? &l.scan_beams
                        : name == "horizon_steps" ? &l.horizon_steps
                        : name == "spheres"       ? &l.spheres
                        : name == "world_objects" ? &l.world_objects
                        : name == "sim_steps"     ? &l.sim_steps
                        : name == "message_bytes" ? &l.message_bytes
                        : name == "urdf_links"    ? &l.urdf_links
                                                  : nullptr;
  if (!field) {
    throw InputError(where + ": unknown limit '" + name +
                     "' (grid_cells, image_pixels, scan_beams, horizon_steps, spheres, world_objects, sim_steps, "
                     "message_bytes, urdf_links)");
  }
  *field = value;
}

void RequireWithinLimit(double count, std::int64_t limit, const char* limit_name, const std::string& what,
                        const std::string& where) {
  if (!(count <= static_cast<double>(limit))) {  // also NaN
    throw InputError(where + ": " + FormatNumber(count) + " " + what + " exceed the limit of " + std::to_string(limit) +
                     " (vigil --limit " + limit_name + "=N <command> raises it)");
  }
}

void RequireRegularFile(const std::filesystem::path& file) {
  namespace fs = std::filesystem;
  std::error_code error;
  const fs::file_status status = fs::status(file, error);
  if (error || status.type() == fs::file_type::not_found) throw InputError(file.string() + ": file not found");
  if (status.type() == fs::file_type::directory) throw InputError(file.string() + ": is a directory, not a file");
  if (status.type() != fs::file_type::regular) {
    throw InputError(file.string() + ": not a regular file (a FIFO, socket or device), which Vigil does not read");
  }
}

void RequireOutputFolder(const std::filesystem::path& folder, const std::string& where) {
  namespace fs = std::filesystem;
  if (folder.empty()) throw InputError(where + ": an output folder is needed, got an empty path");
  std::error_code error;
  fs::create_directories(folder, error);
  if (error || !fs::is_directory(folder)) {
    throw InputError(where + ": cannot create the output folder '" + folder.string() + "'" +
                     (error ? ": " + error.message() : ": a file is in the way"));
  }
}

void RequireFileToReadWhole(const std::filesystem::path& file) {
  RequireRegularFile(file);
  RequireWithinLimit(static_cast<double>(std::filesystem::file_size(file)), Limits().message_bytes, "message_bytes",
                     "bytes", file.string());
}

double RequireFinite(double value, const std::string& where) {
  if (!std::isfinite(value)) throw InputError(where + ": must be finite, got " + FormatNumber(value));
  return value;
}

double RequirePositive(double value, const std::string& where) {
  if (!(std::isfinite(value) && value > 0)) throw InputError(where + ": must be positive and finite, got " + FormatNumber(value));
  return value;
}

double RequireNonNegative(double value, const std::string& where) {
  if (!(std::isfinite(value) && value >= 0)) {
    throw InputError(where + ": must be zero or positive and finite, got " + FormatNumber(value));
  }
  return value;
}

double RequireInRange(double value, double lo, double hi, const std::string& where) {
  if (!(value >= lo && value <= hi)) {
    throw InputError(where + ": must lie in [" + FormatNumber(lo) + ", " + FormatNumber(hi) + "], got " + FormatNumber(value));
  }
  return value;
}

void RequirePose(const Eigen::Isometry3d& X, const std::string& where) {
  const Eigen::Vector3d t = X.translation();
  if (!t.allFinite() || t.norm() > 1e5) {
    throw InputError(where + ": the translation (" + FormatNumber(t.x()) + ", " + FormatNumber(t.y()) + ", " +
                     FormatNumber(t.z()) + ") is not finite or lies beyond 100 km");
  }
  const Eigen::Matrix3d R = X.linear();
  if (!R.allFinite() || !(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-6) || !(R.determinant() > 0)) {
    throw InputError(where + ": the rotation is not a finite rotation matrix");
  }
}

void RequireQuaternion(double w, double x, double y, double z, const std::string& where) {
  const double n = std::sqrt(w * w + x * x + y * y + z * z);
  if (!(std::isfinite(n) && n > 1e-9)) {
    throw InputError(where + ": the rotation quaternion (" + FormatNumber(w) + ", " + FormatNumber(x) + ", " +
                     FormatNumber(y) + ", " + FormatNumber(z) + ") is zero or not finite");
  }
}

}  // namespace vigil
