#pragma once
/// @file
/// `vigil bench selffilter`: the robot self-filter on one frame set of the
/// default rig (two 640×480 depth cameras, two 541-beam laser scanners) with
/// the robot in view, against a raw Embree 16-wide packet loop that casts
/// every ray of the same frame set at the same robot scene (the ceiling).

#include <filesystem>

#include "bench/frame_set.h"
#include "bench/harness.h"

namespace vigil::bench {

struct SelfFilterBenchOptions {
  FrameSetSource source;
  int iterations = 200;
};

Report RunSelfFilterBench(const SelfFilterBenchOptions& options);

}  // namespace vigil::bench
