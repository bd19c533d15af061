#pragma once
/// @file
/// `vigil bench kinematics`: FK of all links, all sphere centres and their
/// Jacobians for one robot, per configuration, on one thread.

#include <cstdint>

#include "bench/harness.h"
#include "robot/model.h"

namespace vigil::bench {

struct KinematicsBenchOptions {
  int iterations = 20000;  ///< Timed calls per result.
  std::uint64_t seed = 7;  ///< For the random configurations.
};

/// Results (unit "us", per configuration):
///  - fk_links: ForwardKinematics;
///  - fk_spheres_jacobians: + sphere centres + sphere Jacobians (target ≤ 5 µs);
///  - all_kinematics: + end-effector pose Jacobian;
///  - sphere_hessians: the weighted second derivative of every sphere centre;
///  - reference_fk_spheres_jacobians: robot/reference_kinematics.h, the
///    baseline of the ratio.
Report RunKinematicsBench(const robot::Model& model,
                          const KinematicsBenchOptions& options);

}  // namespace vigil::bench
