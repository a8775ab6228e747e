// The simulated station: a tripod outside a field corner, and the square corners it sees as landmarks.
#include "kp/station_scene.hpp"

#include <cmath>
#include <numbers>
#include <random>

#include "kp/mount.hpp"

namespace kp {

Scene station_scene() {
  Scene s;
  s.pose = {-200.0f, -200.0f, static_cast<float>(36.0 * std::numbers::pi / 180.0)};
  s.mount.pitch_deg = 30.0;
  s.mount.height_mm = 1500.0;
  s.noise_sigma_raw = kKinectV1SigmaRaw;
  s.effects = kinect_v1_effects();
  add_robot(s, {1300.0f, 1200.0f, 0.3f, 300.0f, 250.0f, 320.0f});
  add_robot(s, {2000.0f, 600.0f, 2.0f, 280.0f, 280.0f, 300.0f, RobotShape::kCylinder});
  add_border_walls(s);
  return s;
}

void scene_camera_to_field(const Scene& s, Eigen::Matrix3d& r, Eigen::Vector3d& t) {
  const Eigen::Matrix3d heading =
      Eigen::AngleAxisd(s.pose.heading_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  r = heading * mount_rotation(s.mount);
  t = heading * mount_translation(s.mount) + Eigen::Vector3d(s.pose.x_mm, s.pose.y_mm, 0.0);
}

std::vector<SimLandmark> station_landmarks(const Scene& s) {
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  scene_camera_to_field(s, r, t);
  Scene clean = s;
  clean.effects = SensorEffects{};
  clean.noise_sigma_raw = 0.0;
  std::vector<std::uint16_t> raw(kPixels);
  std::mt19937 rng(1);
  render_depth(clean, raw.data(), rng);
  const DepthModel model(s.device);
  const DeviceConstants& d = s.device;
  std::vector<SimLandmark> out;
  for (const double x : {450.0, 800.0, 1150.0, 1500.0, 1850.0, 2200.0, 2550.0})
    for (const double y : {350.0, 700.0, 1050.0, 1400.0, 1750.0}) {
      bool clear = true;
      for (const TrueObject& o : s.truth) clear = clear && std::hypot(o.x_mm - x, o.y_mm - y) > 350.0;
      const Eigen::Vector3d p = r.transpose() * (Eigen::Vector3d(x, y, 0.0) - t);
      const double depth = -p.z(), u = d.cx_px + d.focal_px * p.x() / depth,
                   v = d.cy_px - d.focal_px * p.y() / depth;
      if (!clear || depth > 3500.0 || u < 20 || u > 600 || v < 20 || v > 460) continue;
      const double seen = model.depth_mm(
          raw[static_cast<std::size_t>(std::lround(v)) * kWidth + static_cast<std::size_t>(std::lround(u))]);
      if (std::fabs(seen - depth) < 0.01 * depth) out.push_back({u, v, x, y, 0.0});
    }
  return out;
}

}  // namespace kp
