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

/// Translation camera -> robot (mm).
Eigen::Vector3d mount_translation(const MountConfig& m);

/// Per-pixel robot-frame rays, computed once at start-up: point_robot = depth * ray(u, v) + origin.
class RobotRays {
 public:
  RobotRays(const DepthModel& model, const MountConfig& mount);

  const Vec3f& ray(int index) const { return rays_[static_cast<std::size_t>(index)]; }
  const Vec3f& origin() const { return origin_; }

  /// Robot-frame point of pixel index (v * 640 + u) at optical depth depth_mm.
  Vec3f point(int index, float depth_mm) const {
    const Vec3f& r = ray(index);
    return {origin_.x + r.x * depth_mm, origin_.y + r.y * depth_mm, origin_.z + r.z * depth_mm};
  }

 private:
  std::vector<Vec3f> rays_;
  Vec3f origin_;
};

}  // namespace kp
