#pragma once
/// @file
/// A sensor's rays in groups of 16, the width of an Embree packet: 4×4 pixel
/// tiles of a camera image (coherent rays), 16 consecutive beams of a scan.

#include <Eigen/Geometry>

#include "perception/sensor.h"
#include "raycast/scene.h"

namespace vigil::perception {

/// A camera's world-frame ray directions at rotation R_WS, as an affine
/// function of the pixel: dir_W(u, v) = R_WS · ((u − cx)/fx, (v − cy)/fy, 1)
/// = origin + u·du + v·dv (Sensor::RayDirection's model, in float and
/// without a division per pixel). t along it is the depth.
struct CameraRayBasis {
  CameraRayBasis() = default;  ///< All zero: for sensors that are not cameras.
  CameraRayBasis(const PinholeIntrinsics& camera, const Eigen::Matrix3f& R_WS)
      : du(R_WS.col(0) / static_cast<float>(camera.fx)),
        dv(R_WS.col(1) / static_cast<float>(camera.fy)),
        origin(R_WS.col(2) - static_cast<float>(camera.cx) * du - static_cast<float>(camera.cy) * dv) {}
  /// The direction of pixel (0, v): add u·du for pixel (u, v).
  Eigen::Vector3f Row(int v) const { return origin + static_cast<float>(v) * dv; }
  Eigen::Vector3f operator()(int u, int v) const { return Row(v) + static_cast<float>(u) * du; }

  Eigen::Vector3f du = Eigen::Vector3f::Zero(), dv = Eigen::Vector3f::Zero(),
                  origin = Eigen::Vector3f::Zero();
};

class RayTiles {
 public:
  static constexpr int kTile = 4;  ///< Camera tiles are kTile × kTile pixels.

  explicit RayTiles(const Sensor& sensor);

  int num_tiles() const { return tiles_x_ * tiles_y_; }
  int tiles_x() const { return tiles_x_; }
  int tiles_y() const { return tiles_y_; }
  /// Writes the ray indices of tile t into rays[0..count) and returns count.
  int Rays(int tile, int rays[16]) const;
  /// The tile holding camera pixel (u, v).
  int TileOfPixel(int u, int v) const { return (v / kTile) * tiles_x_ + u / kTile; }

  /// Fills a packet with the world-frame rays `rays[0..count)` of the sensor
  /// at X_WS, each traced over t in [0, t_far[lane]]; other lanes are off.
  /// t is then in the sensor's value units (depth or range).
  void FillPacket(const Eigen::Isometry3f& X_WS, const int* rays, int count,
                  const float* t_far, raycast::RayHitPacket16& packet) const;

 private:
  const Sensor& sensor_;
  int tiles_x_ = 0;
  int tiles_y_ = 0;
};

}  // namespace vigil::perception
