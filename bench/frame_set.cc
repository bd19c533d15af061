#include "bench/frame_set.h"

#include "perception/sensor_yaml.h"
#include "perception/simulator.h"
#include "robot/loader.h"

namespace vigil::bench {

SimulatedFrameSet::SimulatedFrameSet(const FrameSetSource& source)
    : model(robot::LoadRobot(source.robot)),
      rig(perception::LoadSensorRig(source.rig, model)),
      world(perception::LoadWorld(source.world)),
      robot(std::make_unique<raycast::RobotScene>(device, model)),
      scene(std::make_unique<perception::WorldScene>(device, world)),
      data(model) {
  scene->SetTime(source.time_s);
  robot::ForwardKinematics(model, data, model.home);
  robot->Update(data);
  for (int s = 0; s < static_cast<int>(rig.sensors.size()); ++s) {
    poses.push_back(perception::SensorPose(rig.sensors[s], data));
    frames.push_back(perception::SimulateFrame(rig, s, poses[s], *scene, *robot, source.time_s, 0).frame);
    rays += rig.sensors[s].num_rays();
  }
}

}  // namespace vigil::bench
