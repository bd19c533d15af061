#pragma once
/// @file
/// `vigil bench monitoring`: the whole monitoring of one frame set of the
/// default rig (two 640×480 depth cameras, two 541-beam scanners) over a
/// 6 × 6 × 2.5 m close range at 10 cm and at 5 cm, stage by stage and end to
/// end, against a reference that classifies the same frames with OctoMap's
/// ray casting; plus the conservativeness on the simulated scene.

#include <filesystem>

#include "bench/frame_set.h"
#include "bench/harness.h"

namespace vigil::bench {

struct MonitoringBenchOptions {
  FrameSetSource source;
  int iterations = 50;
  int reference_iterations = 3;
};

Report RunMonitoringBench(const MonitoringBenchOptions& options);

}  // namespace vigil::bench
