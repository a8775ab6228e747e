// Stage 2: mount compensation, precomputed as one robot-frame ray per pixel.
#include "kp/mount.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

namespace kp {

Eigen::Matrix3d mount_rotation(const MountConfig& m) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  // Camera axes (X right, Y up, looking along -Z) expressed in a level robot frame (x fwd, y left, z up).
  Eigen::Matrix3d base;
  base << 0, 0, -1,  //
      -1, 0, 0,      //
      0, 1, 0;
  const Eigen::Matrix3d pitch =
      Eigen::AngleAxisd(m.pitch_deg * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d roll =
      Eigen::AngleAxisd(m.roll_deg * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d yaw =
      Eigen::AngleAxisd(m.yaw_deg * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return yaw * pitch * roll * base;
}

Eigen::Vector3d mount_translation(const MountConfig& m) {
  return {m.forward_mm, m.lateral_mm, m.height_mm};
}

RobotRays::RobotRays(const DepthModel& model, const MountConfig& mount) : rays_(kPixels) {
  const Eigen::Matrix3f r = mount_rotation(mount).cast<float>();
  const Eigen::Vector3d t = mount_translation(mount);
  origin_ = {static_cast<float>(t.x()), static_cast<float>(t.y()), static_cast<float>(t.z())};
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const Vec3f c = model.camera_ray(u, v);
      const Eigen::Vector3f w = r * Eigen::Vector3f(c.x, c.y, c.z);
      rays_[static_cast<std::size_t>(v * kWidth + u)] = {w.x(), w.y(), w.z()};
    }
  }
}

}  // namespace kp
