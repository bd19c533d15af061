#pragma once
/// @file
/// The controller YAML (format: data/controllers/README.md): which
/// controller runs, and every parameter of it. Any key may be left out; the
/// defaults are the paper's Section V-A and Vigil's tuned Ipopt options.

#include <filesystem>
#include <memory>
#include <string>

#include "control/baselines.h"
#include "control/controller.h"

namespace vigil::control {

struct ControllerConfig {
  std::string type = "nmpc";  ///< nmpc | potential_field | separation_monitoring
  NmpcControllerOptions nmpc;
  PotentialFieldOptions potential_field;
  SeparationMonitoringOptions separation_monitoring;

  /// One Ts for every controller [s].
  void SetTs(double Ts);
};

/// @throws InputError "<file>:<line>: <field>: <problem>" for a missing or
///   malformed file, an unknown key or an out-of-range value.
ControllerConfig LoadControllerConfig(const std::filesystem::path& file);

/// The configured controller; the model must outlive it.
std::unique_ptr<Controller> MakeController(const robot::Model& model, const ControllerConfig& config);

}  // namespace vigil::control
