// Tests of the station's landmark calibration: the weighted SVD transform, and a rendered station beside the
// field calibrated from 10 recordings with landmark pixels off by up to 2 px and the Kinect's depth noise.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "kp/mount.hpp"
#include "kp/scene_render.hpp"
#include "kp/station_fit.hpp"

namespace kp {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(StationFit, TheWeightedSvdTransformIsRecoveredExactly) {
  const Eigen::Matrix3d r =
      (Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(-0.5, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  const Eigen::Vector3d t(-200.0, 300.0, 1500.0);
  std::vector<Eigen::Vector3d> from, to;
  std::vector<double> w;
  for (const auto& p :
       {Eigen::Vector3d(100, 0, -1000), Eigen::Vector3d(-400, 200, -2500), Eigen::Vector3d(300, -300, -1800),
        Eigen::Vector3d(0, 500, -3000), Eigen::Vector3d(-100, -100, -900)}) {
    from.push_back(p);
    to.emplace_back(r * p + t);
    w.push_back(1.0 / p.squaredNorm());
  }
  const RigidTransform got = weighted_rigid_transform(from, to, w);
  EXPECT_LT((got.rotation - r).norm(), 1e-9);
  EXPECT_LT((got.translation - t).norm(), 1e-6);
  // four points in one plane: still a rotation (no reflection)
  const RigidTransform flat = weighted_rigid_transform(std::span(from).first(4), std::span(to).first(4),
                                                       std::span<const double>(w).first(4));
  EXPECT_NEAR(flat.rotation.determinant(), 1.0, 1e-9);
  EXPECT_LT((flat.rotation - r).norm(), 1e-9);
}

// A Kinect on a 1.5 m tripod outside a field corner, looking across the field at 30 degrees down, two robots
// on the field, the border walls.
Scene station_scene() {
  Scene s;
  s.pose = {-200.0f, -200.0f, static_cast<float>(36.0 * kDeg)};
  s.mount.pitch_deg = 30.0;
  s.mount.height_mm = 1500.0;
  s.noise_sigma_raw = kKinectV1SigmaRaw;
  s.effects = kinect_v1_effects();
  add_robot(s, {1300.0f, 1200.0f, 0.3f, 300.0f, 250.0f, 320.0f});
  add_robot(s, {2000.0f, 600.0f, 2.0f, 280.0f, 280.0f, 300.0f, RobotShape::kCylinder});
  add_border_walls(s);
  return s;
}

// The true camera -> field transform of a scene: the mount on the robot, the robot on the field.
RigidTransform true_transform(const Scene& s) {
  const Eigen::Matrix3d heading =
      Eigen::AngleAxisd(s.pose.heading_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return {heading * mount_rotation(s.mount),
          heading * mount_translation(s.mount) + Eigen::Vector3d(s.pose.x_mm, s.pose.y_mm, 0.0)};
}

// The corners of the field's squares (350 mm) in view, off the robots and not hidden by them (the noise-free
// frame reads their depth within 1 %): the landmarks, at their exact pixels.
std::vector<Landmark> landmarks_in_view(const Scene& s, const DeviceConstants& d) {
  const RigidTransform t = true_transform(s);
  Scene clean = s;
  clean.effects = SensorEffects{};
  clean.noise_sigma_raw = 0.0;
  std::vector<std::uint16_t> raw(kPixels);
  std::mt19937 rng(1);
  render_depth(clean, raw.data(), rng);
  const DepthModel model(d);
  std::vector<Landmark> out;
  for (const double x : {800.0, 1150.0, 1500.0, 1850.0, 2200.0})
    for (const double y : {350.0, 700.0, 1050.0, 1400.0, 1750.0}) {
      bool clear = true;
      for (const TrueObject& o : s.truth) clear = clear && std::hypot(o.x_mm - x, o.y_mm - y) > 350.0;
      const Eigen::Vector3d p = t.rotation.transpose() * (Eigen::Vector3d(x, y, 0.0) - t.translation);
      const double depth = -p.z(), u = d.cx_px + d.focal_px * p.x() / depth,
                   v = d.cy_px - d.focal_px * p.y() / depth;
      if (!clear || depth > 3500.0 || u < 20 || u > 600 || v < 20 || v > 460) continue;
      const double seen = model.depth_mm(
          raw[static_cast<std::size_t>(std::lround(v)) * kWidth + static_cast<std::size_t>(std::lround(u))]);
      if (std::fabs(seen - depth) < 0.01 * depth) out.push_back({u, v, x, y, 0.0});
    }
  return out;
}

// One recording of scene s (noise from rng) calibrated on landmarks lm; cam gets their camera points.
StationFit calibrate_on(const Scene& s, const std::vector<Landmark>& lm, std::mt19937& rng,
                        std::vector<Eigen::Vector3d>& cam) {
  const DeviceConstants dev;
  const DepthModel model(dev);
  std::vector<std::uint16_t> raw(kPixels);
  render_depth(s, raw.data(), rng);
  cam.clear();
  for (const Landmark& l : lm) {
    Eigen::Vector3d p;
    EXPECT_TRUE(landmark_camera_point(raw.data(), model, l, p));
    cam.push_back(p);
  }
  std::vector<Vec3f> floor;
  sample_camera_points(raw.data(), model, MountFitConfig{}, floor);
  return fit_station(lm, cam, floor, dev, MountFitConfig{});
}

// Ten recordings: each landmark pixel off by up to 2 px, the depth noise of a Kinect v1. The extrinsics agree
// within tenths of a degree and 10-20 mm, and each lies near the true one.
TEST(StationFit, TenRecordingsAgreeWithinTenthsOfADegreeAndTwentyMillimetres) {
  const Scene s = station_scene();
  const DeviceConstants dev;
  const DepthModel model(dev);
  const std::vector<Landmark> exact = landmarks_in_view(s, dev);
  ASSERT_GE(exact.size(), 8u);
  const RigidTransform truth = true_transform(s);
  std::vector<std::uint16_t> raw(kPixels);
  std::vector<double> pitch, roll, yaw, x, y, h;
  double worst_rms = 0.0;
  for (std::uint32_t k = 0; k < 10; ++k) {
    std::mt19937 rng(100 + k);
    std::uniform_real_distribution<double> off(-2.0, 2.0);
    std::vector<Landmark> lm = exact;
    for (Landmark& l : lm) {
      l.u_px += off(rng);
      l.v_px += off(rng);
    }
    std::vector<Eigen::Vector3d> cam;
    const StationFit f = calibrate_on(s, lm, rng, cam);
    ASSERT_TRUE(f.ok) << f.error;
    EXPECT_TRUE(f.floor_refined);
    EXPECT_EQ(f.residual_mm.size(), lm.size());
    worst_rms = std::max(worst_rms, f.rms_mm);
    pitch.push_back(f.pitch_deg);
    roll.push_back(f.roll_deg);
    yaw.push_back(f.yaw_deg);
    x.push_back(f.x_mm);
    y.push_back(f.y_mm);
    h.push_back(f.height_mm);
  }
  const auto spread = [](const std::vector<double>& v) {
    return *std::max_element(v.begin(), v.end()) - *std::min_element(v.begin(), v.end());
  };
  std::printf("spread: pitch %.3f roll %.3f yaw %.3f deg, x %.1f y %.1f h %.1f mm; worst rms %.1f mm\n",
              spread(pitch), spread(roll), spread(yaw), spread(x), spread(y), spread(h), worst_rms);
  // measured here: pitch 0.13, roll 0.11, yaw 0.43 degree; x 10.8, y 12.6, height 3.1 mm. Over ten such
  // groups of ten (other seeds) at most 0.28, 0.22 and 0.50 degree, 13.3, 15.4 and 6.5 mm: the issue's
  // target (0.2 degree, 10 mm) holds for the height only (docs/tracking.md)
  EXPECT_LE(spread(pitch), 0.35);
  EXPECT_LE(spread(roll), 0.3);
  EXPECT_LE(spread(yaw), 0.6);
  for (const auto* v : {&x, &y}) EXPECT_LE(spread(*v), 20.0);
  EXPECT_LE(spread(h), 10.0);
  EXPECT_LE(worst_rms, 30.0);  // (measured 19.6 mm: the landmarks' depth noise, up to 3.4 m away)
  for (std::size_t k = 0; k < pitch.size(); ++k) {  // and near the truth
    EXPECT_NEAR(pitch[k], 30.0, 0.3);
    EXPECT_NEAR(roll[k], 0.0, 0.3);
    EXPECT_NEAR(yaw[k], 36.0, 0.3);
    EXPECT_NEAR(x[k], truth.translation.x(), 15.0);
    EXPECT_NEAR(y[k], truth.translation.y(), 15.0);
    EXPECT_NEAR(h[k], 1500.0, 10.0);
  }
}

// A landmark given the wrong field position (a square too far) is left out and named; fewer than four
// landmarks are refused with a message.
TEST(StationFit, AWrongLandmarkIsRejectedAndTooFewAreRefused) {
  const Scene s = station_scene();
  const DeviceConstants dev;
  const DepthModel model(dev);
  std::vector<Landmark> lm = landmarks_in_view(s, dev);
  ASSERT_GE(lm.size(), 8u);
  lm[3].x_mm += 350.0;
  std::mt19937 rng(7);
  std::vector<Eigen::Vector3d> cam;
  const StationFit f = calibrate_on(s, lm, rng, cam);
  ASSERT_TRUE(f.ok) << f.error;
  for (std::size_t i = 0; i < lm.size(); ++i) EXPECT_EQ(f.rejected[i], i == 3) << i;
  EXPECT_GT(f.residual_mm[3], 300.0);
  EXPECT_LT(f.rms_mm, 25.0);
  EXPECT_NEAR(f.yaw_deg, 36.0, 0.3);
  const StationFit few =
      fit_station(std::span(lm).first(3), std::span(cam).first(3), {}, dev, MountFitConfig{});
  EXPECT_FALSE(few.ok);
  EXPECT_NE(few.error.find("at least 4 landmarks"), std::string::npos);
}

}  // namespace
}  // namespace kp
