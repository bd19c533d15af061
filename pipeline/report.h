#pragma once
/// @file
/// report.html of `vigil sim`: one self-contained file that opens offline
/// (no network, no external script): Fig. 5/6/8-style plots of the errors,
/// the minimum distance, the computation time and the platform path (with
/// and, where the scenario has people, without them), and a 3D replay of
/// the robot's spheres, the occupied and occluded obstacle nodes in two
/// colours and the robot–obstacle distance lines (Fig. 7). Plain canvas
/// drawing; the page writes "drawn: …" into #status when it has drawn.

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fusion/monitor.h"
#include "robot/kinematics.h"
#include "robot/model.h"

namespace vigil::pipeline {

struct ReportStep {
  double t_s = 0;
  double position_error_m = 0, orientation_error_deg = 0, min_distance_m = 0;
  double total_ms = 0, control_ms = 0, monitoring_ms = 0;
  double base_x = 0, base_y = 0;
};

/// One 3D frame of the replay.
struct ReportFrame {
  double t_s = 0;
  std::vector<Eigen::Vector4f> robot_spheres;  ///< x, y, z, radius.
  std::vector<Eigen::Vector3f> occupied;       ///< Obstacle node centres, measured.
  std::vector<Eigen::Vector3f> occluded;       ///< Obstacle node centres, only occluded.
  std::vector<std::pair<Eigen::Vector3f, Eigen::Vector3f>> distance_lines;  ///< Robot sphere → obstacle.
  float cell_m = 0.1f;
};

struct ReportData {
  std::string title;
  std::string distance_label = "Minimum robot-obstacle distance (true geometry)";
  std::vector<ReportStep> steps;
  std::vector<ReportFrame> frames;
  /// The platform path of the same scenario without its people (empty: none).
  std::vector<Eigen::Vector2d> path_without_people;
};

/// A replay frame from a pipeline step: the robot's spheres at `data`, the
/// obstacle nodes within 2.5 m of the base (occupied and only-occluded
/// apart), and the pairs closer than 0.5 m.
ReportFrame MakeReportFrame(const robot::Model& model, const robot::Data& data, const fusion::MonitorResult& monitor, double t_s);

/// @throws InputError when the file cannot be written.
void WriteReport(const std::filesystem::path& file, const ReportData& data);

}  // namespace vigil::pipeline
