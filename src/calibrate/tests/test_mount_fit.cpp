// Tests of calibrate --mount's floor plane: rendered mounts recovered, too little floor refused, real frames.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "kp/dump_reader.hpp"
#include "kp/dump_writer.hpp"
#include "kp/mount.hpp"
#include "kp/mount_fit.hpp"
#include "kp/scene_render.hpp"

namespace kp {
namespace {

const std::string kReal = KP_REAL_KINECT_DIR;

// A field with elements, a robot and the border walls, seen with the Kinect's effects from mount m.
Scene cluttered_field(const MountConfig& m, std::uint32_t seed) {
  Scene s;
  s.mount = m;
  s.pose = {1500.0f, 300.0f, static_cast<float>(std::numbers::pi / 2)};
  s.noise_sigma_raw = kKinectV1SigmaRaw;
  s.effects = kinect_v1_effects();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> x(900.0f, 2100.0f), y(700.0f, 1700.0f);
  add_element(s, ElementClass::kPawn, x(rng), y(rng));
  add_element(s, ElementClass::kPawn, x(rng), y(rng));
  add_element(s, ElementClass::kTwoPawns, x(rng), y(rng));
  add_element(s, ElementClass::kKing, x(rng), y(rng));
  add_robot(s, {1200.0f, 1500.0f, 0.4f, 300.0f, 250.0f, 300.0f});
  add_border_walls(s);
  return s;
}

// The mount fitted to frames rendered from scene s.
MountEstimate fit_rendered(const Scene& s, int frames) {
  const MountFitConfig c;
  const DepthModel model(s.device);
  std::mt19937 rng(7);
  std::vector<std::uint16_t> raw(kPixels);
  std::vector<Vec3f> points;
  for (int k = 0; k < frames; ++k) {
    render_depth(s, raw.data(), rng);
    sample_camera_points(raw.data(), model, c, points);
  }
  return mount_from_plane(fit_floor_plane(points, c));
}

TEST(MountFit, RecoversRenderedMountsWithElementsOnTheField) {
  const double pitches[] = {5.0, 12.0, 18.5, 25.0};
  const double heights[] = {150.0, 300.0, 450.0};
  const double rolls[] = {-3.0, 0.0, 2.0};
  int k = 0;
  for (const double pitch : pitches) {
    for (const double height : heights) {
      MountConfig m;
      m.pitch_deg = pitch;
      m.height_mm = height;
      m.roll_deg = rolls[k % 3];
      const MountEstimate e = fit_rendered(cluttered_field(m, static_cast<std::uint32_t>(++k)), 2);
      SCOPED_TRACE("pitch " + std::to_string(pitch) + ", height " + std::to_string(height));
      ASSERT_TRUE(e.ok);
      // the targets: 0.3 deg and 8 mm; measured at most 0.07 deg, 0.02 deg and 0.7 mm
      EXPECT_NEAR(e.pitch_deg, m.pitch_deg, 0.15);
      EXPECT_NEAR(e.roll_deg, m.roll_deg, 0.1);
      EXPECT_NEAR(e.height_mm, m.height_mm, 2.0);
      EXPECT_GT(e.plane.inliers, e.plane.samples / 3);
    }
  }
}

TEST(MountFit, ConvertsThePlaneBackToTheMountRotation) {
  MountConfig m;
  m.pitch_deg = 21.0;
  m.roll_deg = -4.0;
  m.height_mm = 333.0;
  const Eigen::Vector3d up =
      mount_rotation(m).transpose() * Eigen::Vector3d::UnitZ();  // floor normal, camera
  PlaneFit p;
  p.ok = true;
  p.nx = up.x(), p.ny = up.y(), p.nz = up.z();
  p.distance_mm = m.height_mm;
  const MountEstimate e = mount_from_plane(p);
  EXPECT_NEAR(e.pitch_deg, 21.0, 1e-9);
  EXPECT_NEAR(e.roll_deg, -4.0, 1e-9);
  EXPECT_DOUBLE_EQ(e.height_mm, 333.0);
}

TEST(MountFit, AWallAheadIsNotTakenForTheFloor) {
  MountConfig m;
  m.pitch_deg = -15.0;  // looking up: the floor is out of view
  Scene s;
  s.mount = m;
  s.pose = {1500.0f, 300.0f, static_cast<float>(std::numbers::pi / 2)};
  s.boxes.push_back({1500.0f, 1300.0f, 1500.0f, 10.0f, 0.0f, 2000.0f, 0.0f});  // a 2 m wall 1 m ahead
  const MountEstimate e = fit_rendered(s, 1);
  EXPECT_FALSE(e.ok);
  std::vector<Vec3f> none;
  EXPECT_FALSE(fit_floor_plane(none, MountFitConfig{}).ok);
}

// A level sensor 150 mm high sees the floor from 345 mm on; a wall ends it.
Scene floor_ending_at(float wall_mm) {
  Scene s;
  s.mount.pitch_deg = 2.0;
  s.mount.height_mm = 150.0;
  s.pose = {1500.0f, 300.0f, static_cast<float>(std::numbers::pi / 2)};
  s.boxes.push_back({1500.0f, 300.0f + wall_mm, 1500.0f, 10.0f, 0.0f, 2000.0f, 0.0f});
  return s;
}

TEST(MountFit, AFloorEndingAtANearWallIsStillTheFloor) {
  const MountEstimate e = fit_rendered(floor_ending_at(1000.0f), 1);  // 23 % of the samples are floor
  ASSERT_TRUE(e.ok) << e.error;
  EXPECT_NEAR(e.pitch_deg, 2.0, 0.15);
  EXPECT_NEAR(e.roll_deg, 0.0, 0.15);
  EXPECT_NEAR(e.height_mm, 150.0, 3.0);
}

TEST(MountFit, AFloorStripBelowTheMinimumShareIsTooLittleFloor) {
  const MountEstimate e = fit_rendered(floor_ending_at(600.0f), 1);  // 8 % of the samples are floor
  EXPECT_FALSE(e.ok);
  EXPECT_GT(e.plane.inliers, 0u);
  EXPECT_LT(static_cast<double>(e.plane.inliers), 0.10 * static_cast<double>(e.plane.samples));
}

TEST(MountFit, ADumpGivesTheMountAndTheAccelerometersPitch) {
  MountConfig m;
  m.pitch_deg = 16.0;
  m.height_mm = 270.0;
  const Scene s = cluttered_field(m, 3);
  const std::string dir = ::testing::TempDir() + "/kp-mount-dump";
  std::filesystem::remove_all(dir);
  DumpWriter w;
  std::string err;
  ASSERT_TRUE(w.open(dir, err)) << err;
  std::mt19937 rng(1);
  std::vector<std::uint16_t> raw(kPixels);
  for (int k = 0; k < 3; ++k) {
    render_depth(s, raw.data(), rng);
    AccelSample a;
    a.accel_y = static_cast<std::int16_t>(std::lround(-819.0 * std::cos(17.0 * std::numbers::pi / 180.0)));
    a.accel_z = static_cast<std::int16_t>(std::lround(819.0 * std::sin(17.0 * std::numbers::pi / 180.0)));
    const auto ts = static_cast<std::uint32_t>(2000000 * (k + 1));
    ASSERT_TRUE(w.write_depth(raw.data(), 100.0 + k / 30.0, ts, err)) << err;
    ASSERT_TRUE(w.write_accel(a, 100.001 + k / 30.0, ts, err)) << err;
  }
  ASSERT_TRUE(w.close(err)) << err;
  MountEstimate e;
  ASSERT_TRUE(estimate_mount_from_dump(dir, s.device, MountFitConfig{}, e, err)) << err;
  ASSERT_TRUE(e.ok) << e.error;
  EXPECT_EQ(e.frames, 3);
  EXPECT_NEAR(e.pitch_deg, 16.0, 0.3);
  EXPECT_NEAR(e.height_mm, 270.0, 8.0);
  EXPECT_EQ(e.accel_samples, 3);
  EXPECT_NEAR(e.accel_pitch_deg, 17.0, 0.1);
  EXPECT_FALSE(estimate_mount_from_dump(dir + "-missing", s.device, MountFitConfig{}, e, err));
}

// goodies-block1: the table top is the floor; tests/data/goodies-block1.toml holds its mount.
TEST(MountFit, TheRealTableTopGivesTheConfiguredMount) {
  DeviceConstants d;
  d.min_depth_mm = 400.0;
  MountEstimate e;
  std::string err;
  ASSERT_TRUE(estimate_mount_from_dump(kReal + "/goodies-block1", d, MountFitConfig{}, e, err)) << err;
  ASSERT_TRUE(e.ok) << e.error;
  // the targets: 0.5 deg and 8 mm; measured 47.55 deg, -7.26 deg, 589.6 mm
  EXPECT_NEAR(e.pitch_deg, 47.5, 0.3);
  EXPECT_NEAR(e.roll_deg, -7.0, 0.4);
  EXPECT_NEAR(e.height_mm, 589.0, 3.0);
}

// goodies-ceiling, a clean matte plane: the fit's RMS is within the sensor's noise there (kinect-v1.md:
// 0.93 raw units, that is 0.93 D^2 / 344 000 mm along the line of sight at depth D with these constants).
TEST(MountFit, TheRealCeilingsRmsIsTheSensorsNoise) {
  DumpReader r;
  std::string err;
  ASSERT_TRUE(r.open(kReal + "/goodies-ceiling", err)) << err;
  std::vector<std::uint16_t> raw(kPixels);
  ASSERT_TRUE(DumpReader::read_depth(r.entries()[0], raw.data(), err)) << err;
  MountFitConfig c;
  c.up_cone_deg = 180.0;  // any plane
  c.max_depth_mm = 4000.0;
  const DepthModel model{DeviceConstants{}};
  std::vector<Vec3f> points;
  sample_camera_points(raw.data(), model, c, points);
  const PlaneFit p = fit_floor_plane(points, c);
  ASSERT_TRUE(p.ok);
  double noise_sq = 0.0;
  for (const Vec3f& q : points) {
    const double sigma = 0.93 * q.z * q.z / 344000.0;
    noise_sq += sigma * sigma;
  }
  const double noise_mm = std::sqrt(noise_sq / static_cast<double>(points.size()));
  EXPECT_LT(p.rms_mm, noise_mm);
  EXPECT_GT(p.inliers, points.size() * 95 / 100);
}

}  // namespace
}  // namespace kp
