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

double gravity_pitch_deg(double ay, double az) {
  return std::atan2(az, -ay) * 180.0 / std::numbers::pi;
}

Eigen::Vector3d mount_translation(const MountConfig& m) {
  return {m.forward_mm, m.lateral_mm, m.height_mm};
}

RobotRays::RobotRays(const DepthModel& model, const MountConfig& mount)
    : xu_(model.ray_x_table()), yv_(model.ray_y_table()), row_(kHeight) {
  aim(mount);
}

void RobotRays::aim(const MountConfig& mount) {
  rotation_ = mount_rotation(mount);
  const Eigen::Matrix3d& r = rotation_;
  const Eigen::Vector3d t = mount_translation(mount);
  origin_ = {static_cast<float>(t.x()), static_cast<float>(t.y()), static_cast<float>(t.z())};
  col_ = {static_cast<float>(r(0, 0)), static_cast<float>(r(1, 0)), static_cast<float>(r(2, 0))};
  for (std::size_t v = 0; v < row_.size(); ++v) {
    const Eigen::Vector3d b = yv_[v] * r.col(1) - r.col(2);
    row_[v] = {static_cast<float>(b.x()), static_cast<float>(b.y()), static_cast<float>(b.z())};
  }
}

}  // namespace kp
