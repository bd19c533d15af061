#pragma once
/// @file
/// `vigil bench selffilter`: the robot self-filter on one frame set of the
/// default rig (two 640×480 depth cameras, two 541-beam laser scanners) with
/// the robot in view, against a raw Embree 16-wide packet loop that casts
/// every ray of the same frame set at the same robot scene (the ceiling).

#include <filesystem>

#include "bench/harness.h"

namespace vigil::bench {

struct SelfFilterBenchOptions {
  std::filesystem::path robot;  ///< Robot YAML.
  std::filesystem::path rig;    ///< Sensor rig YAML.
  std::filesystem::path world;  ///< World YAML the frames are simulated in.
  double time_s = 6.0;          ///< World time (the default: a person reaching in).
  int iterations = 200;
  int threads = 2;
};

Report RunSelfFilterBench(const SelfFilterBenchOptions& options);

}  // namespace vigil::bench
