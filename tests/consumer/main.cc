// Embeds Vigil as a perception front end through the installed headers:
// loads the robot, its rig and the controller, runs one pipeline step on
// empty frames, and prints the command.
#include <iostream>

#include "perception/sensor_yaml.h"
#include "pipeline/pipeline.h"
#include "robot/kinematics.h"
#include "robot/loader.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: consumer DATA_DIR\n";
    return 2;
  }
  const std::string data = argv[1];
  const vigil::robot::Model model = vigil::robot::LoadRobot(data + "/robots/omni_iiwa14/omni_iiwa14.yaml");
  const vigil::perception::SensorRig rig =
      vigil::perception::LoadSensorRig(data + "/sensors/omni_iiwa14_rig.yaml", model);
  vigil::pipeline::Pipeline pipeline(model, rig,
                                     vigil::control::LoadControllerConfig(data + "/controllers/nmpc.yaml"));
  vigil::robot::Data kin(model);
  vigil::robot::ForwardKinematics(model, kin, model.home);
  const std::vector<Eigen::Matrix<double, 7, 1>> y_ref(pipeline.horizon(),
                                                       vigil::robot::EndEffectorPoseVector(model, kin));
  std::vector<vigil::perception::DepthFrame> frames(rig.sensors.size());  // no data yet
  const auto& out = pipeline.Step(frames, model.home, Eigen::VectorXd::Zero(model.num_dofs()), 0.0, y_ref);
  std::cout << "consumer: " << out.command.v.size() << " joint velocities, source "
            << vigil::safety::ToString(out.command.shield.source) << ", " << out.timings.Named().size() << " stages\n";
  return out.command.v.allFinite() ? 0 : 1;
}
