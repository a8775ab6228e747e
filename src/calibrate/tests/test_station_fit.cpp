// Tests of the station's landmark calibration: the weighted SVD transform, and a rendered station beside the
// field calibrated from 10 recordings with landmark pixels off by up to 2 px and the Kinect's depth noise.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "kp/scene_render.hpp"
#include "kp/station_fit.hpp"
#include "kp/station_scene.hpp"

namespace kp {
namespace {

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

// The true camera -> field transform of a scene.
RigidTransform true_transform(const Scene& s) {
  RigidTransform t;
  scene_camera_to_field(s, t.rotation, t.translation);
  return t;
}

// The simulated station's landmarks as the calibration takes them.
std::vector<Landmark> landmarks_in_view(const Scene& s) {
  std::vector<Landmark> out;
  for (const SimLandmark& l : station_landmarks(s)) out.push_back({l.u_px, l.v_px, l.x_mm, l.y_mm, l.z_mm});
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
  const std::vector<Landmark> exact = landmarks_in_view(s);
  ASSERT_GE(exact.size(), 8u);
  const RigidTransform truth = true_transform(s);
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
  // measured here: pitch 0.15, roll 0.09, yaw 0.24 degree; x 10.7, y 9.1, height 3.6 mm. Over ten such
  // groups of ten (seeds 1000 g + 100 + k) at most 0.26, 0.16 and 0.51 degree, 16.2, 17.0 and 7.0 mm: the
  // issue's target (0.2 degree, 10 mm) holds for the height only, in most groups for the tilt
  // (docs/station.md)
  EXPECT_LE(spread(pitch), 0.35);
  EXPECT_LE(spread(roll), 0.3);
  EXPECT_LE(spread(yaw), 0.6);
  for (const auto* v : {&x, &y}) EXPECT_LE(spread(*v), 20.0);
  EXPECT_LE(spread(h), 10.0);
  EXPECT_LE(worst_rms, 30.0);  // (measured 17.6 mm: the landmarks' depth noise, up to 3.4 m away)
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
  std::vector<Landmark> lm = landmarks_in_view(s);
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
