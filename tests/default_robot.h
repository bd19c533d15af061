#pragma once
// The embedded default robot, as most tests load it.

#include "robot/loader.h"

namespace vigil::testing {

/// data/robots/omni_iiwa14 without its collision meshes (kinematics and
/// spheres only: fast to load).
inline robot::Model DefaultRobotWithoutMeshes() {
  robot::RobotLoadOptions options;
  options.load_meshes = false;
  return robot::LoadRobot(VIGIL_DEFAULT_ROBOT, options);
}

}  // namespace vigil::testing
