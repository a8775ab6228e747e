// Stage 2: mount compensation: camera frame to robot frame (x forward, y left, z up, mm, origin on the
// floor).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "kp/depth_model.hpp"
#include "kp/types.hpp"

namespace kp {

/// Where the Kinect sits on the robot (defaults: the paper's 14.5 degrees down, 255 mm high).
struct MountConfig {
  double pitch_deg = 14.5;   ///< tilt down of the optical axis (degrees, positive = down)
  double roll_deg = 0.0;     ///< rotation about the optical axis (degrees, positive = left side up)
  double yaw_deg = 0.0;      ///< rotation about z (degrees, positive = looking left)
  double height_mm = 255.0;  ///< optical centre above the floor (mm)
  double forward_mm = 0.0;   ///< optical centre forward of the robot reference point (mm)
  double lateral_mm = 0.0;   ///< optical centre left of the robot reference point (mm)
};

/// Rotation camera -> robot (paper section 3.3 generalised: rotate by the tilt, add the height, flip z).
Eigen::Matrix3d mount_rotation(const MountConfig& m);

/// Pitch of the optical axis below horizontal, from gravity (degrees, + = down): ay and az are the
/// accelerometer's readings along camera Y and Z in any one unit (counts, m/s^2).
double gravity_pitch_deg(double ay, double az);

/// Translation camera -> robot (mm).
Eigen::Vector3d mount_translation(const MountConfig& m);

/// Per-pixel robot-frame rays, made once at start-up: point_robot = depth * ray(u, v) + origin. The camera
/// ray (x_u, y_v, -1) is separable, so the robot ray is x_u R e_x + (y_v R e_y - R e_z): one term per column
/// and one per row, and no 3.7 MB per-pixel table to stream through the cache.
class RobotRays {
 public:
  RobotRays(const DepthModel& model, const MountConfig& mount);
  /// Re-aims the rays at another mount (a frame's own pitch and roll): the same tables, no allocation.
  void aim(const MountConfig& mount);
  /// Robot-frame ray of pixel index (v * 640 + u), scaled so that its optical depth is 1.
  Vec3f ray(int index) const {
    const int v = index / kWidth, u = index - v * kWidth;
    return ray(u, v);
  }
  Vec3f ray(int u, int v) const {
    const float c = xu_[u];
    const Vec3f& b = row_[static_cast<std::size_t>(v)];
    return {c * col_.x + b.x, c * col_.y + b.y, c * col_.z + b.z};
  }
  const Vec3f& origin() const { return origin_; }
  /// The rotation camera -> robot the rays were made with.
  const Eigen::Matrix3d& rotation() const { return rotation_; }
  /// The column term R e_x and the row terms y_v R e_y - R e_z.
  const Vec3f& column_term() const { return col_; }
  const Vec3f& row_term(int v) const { return row_[static_cast<std::size_t>(v)]; }
  /// Robot-frame point of pixel index (v * 640 + u) at optical depth depth_mm.
  Vec3f point(int index, float depth_mm) const {
    const Vec3f r = ray(index);
    return {origin_.x + depth_mm * r.x, origin_.y + depth_mm * r.y, origin_.z + depth_mm * r.z};
  }

 private:
  const float* xu_;
  const float* yv_;
  Vec3f col_;
  std::vector<Vec3f> row_;
  Vec3f origin_;
  Eigen::Matrix3d rotation_;
};

}  // namespace kp
