#include "perception/ray_tiles.h"

#include <algorithm>

namespace vigil::perception {

RayTiles::RayTiles(const Sensor& sensor) : sensor_(sensor) {
  if (sensor.type == SensorType::kDepthCamera) {
    tiles_x_ = (sensor.camera.width + kTile - 1) / kTile;
    tiles_y_ = (sensor.camera.height + kTile - 1) / kTile;
  } else {
    tiles_x_ = (sensor.num_rays() + 15) / 16;
    tiles_y_ = 1;
  }
}

int RayTiles::Rays(int tile, int rays[16]) const {
  int count = 0;
  if (sensor_.type == SensorType::kDepthCamera) {
    const int u0 = (tile % tiles_x_) * kTile;
    const int v0 = (tile / tiles_x_) * kTile;
    const int u1 = std::min(u0 + kTile, sensor_.camera.width);
    const int v1 = std::min(v0 + kTile, sensor_.camera.height);
    for (int v = v0; v < v1; ++v) {
      for (int u = u0; u < u1; ++u) rays[count++] = v * sensor_.camera.width + u;
    }
  } else {
    const int end = std::min(16 * (tile + 1), sensor_.num_rays());
    for (int i = 16 * tile; i < end; ++i) rays[count++] = i;
  }
  return count;
}

void RayTiles::FillPacket(const Eigen::Isometry3f& X_WS, const int* rays, int count,
                          const float* t_far, raycast::RayHitPacket16& packet) const {
  raycast::Scene::ResetPacket(packet);
  const Eigen::Vector3f o = X_WS.translation();
  const Eigen::Matrix3f R = X_WS.linear();
  const bool camera = sensor_.type == SensorType::kDepthCamera;
  const CameraRayBasis basis = camera ? CameraRayBasis(sensor_.camera, R) : CameraRayBasis();
  for (int lane = 0; lane < count; ++lane) {
    const int v = camera ? rays[lane] / sensor_.camera.width : 0;
    const Eigen::Vector3f d = camera ? basis(rays[lane] - v * sensor_.camera.width, v)
                                     : Eigen::Vector3f(R * sensor_.RayDirection(rays[lane]).cast<float>());
    packet.org_x[lane] = o.x();
    packet.org_y[lane] = o.y();
    packet.org_z[lane] = o.z();
    packet.dir_x[lane] = d.x();
    packet.dir_y[lane] = d.y();
    packet.dir_z[lane] = d.z();
    packet.tfar[lane] = t_far[lane];
  }
}

}  // namespace vigil::perception
