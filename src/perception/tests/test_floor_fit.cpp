// Unit tests of stage 3a: the floor plane absorbs mount error, ignores objects, and falls back when it must.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "kp/floor_fit.hpp"
#include "kp/scene_render.hpp"

namespace kp {
namespace {

struct Rendered {
  std::vector<std::uint16_t> raw = std::vector<std::uint16_t>(kPixels);
};

Scene floor_scene(double pitch, double roll, double height) {
  Scene s;
  s.pose = {1500, 300, 1.5707963f};
  s.mount.pitch_deg = pitch;
  s.mount.roll_deg = roll;
  s.mount.height_mm = height;
  return s;
}

// RMS height of the pixels that really are floor, measured with a plane.
double floor_rms(const std::vector<std::uint16_t>& raw, const DepthModel& m, const RobotRays& rays,
                 const FloorPlane& p) {
  const float inv = 1.0f / std::sqrt(1 + p.a * p.a + p.b * p.b);
  double ss = 0;
  int n = 0;
  for (int i = 0; i < kPixels; ++i) {
    const float d = m.depth_mm(raw[static_cast<std::size_t>(i)]);
    if (d <= 0 || d > 3000) continue;
    const float h = height_above(p, inv, rays.point(i, d));
    ss += double{h} * h;
    ++n;
  }
  return std::sqrt(ss / n);
}

TEST(FloorFit, AbsorbsPitchRollAndHeightError) {
  Scene s = floor_scene(15.0, 0.4, 250.0);  // configured: 14.5, 0, 255
  Rendered r;
  std::mt19937 rng(3);
  render_depth(s, r.raw.data(), rng);
  const DepthModel m(DeviceConstants{});
  const RobotRays rays(m, MountConfig{});
  FloorFitter fitter{FloorConfig{}};
  const FloorPlane fitted = fitter.fit(r.raw.data(), m, rays);
  ASSERT_TRUE(fitted.fitted) << fallback_text(fitted.fallback);
  const double rms_mount = floor_rms(r.raw, m, rays, FloorPlane{});
  const double rms_fit = floor_rms(r.raw, m, rays, fitted);
  EXPECT_GT(rms_mount, 10.0);  // 0.5 degree of pitch: ~17 mm at 2 m
  EXPECT_LT(rms_fit, 3.0);     // the floor is back at height 0 within the raw quantisation
  EXPECT_GT(fitted.points, 1000u);
}

TEST(FloorFit, IgnoresObjectsStandingOnTheFloor) {
  Scene s = floor_scene(14.5, 0.0, 255.0);
  for (int k = 0; k < 6; ++k) add_element(s, ElementClass::kPawn, 1200.0f + 120.0f * k, 900.0f + 150.0f * k);
  add_robot(s, {1500, 1500, 0.2f, 350, 350, 340});
  Rendered r;
  std::mt19937 rng(4);
  render_depth(s, r.raw.data(), rng);
  const DepthModel m(DeviceConstants{});
  const RobotRays rays(m, MountConfig{});
  FloorFitter fitter{FloorConfig{}};
  const FloorPlane p = fitter.fit(r.raw.data(), m, rays);
  ASSERT_TRUE(p.fitted);
  EXPECT_NEAR(p.c_mm, 0.0, 2.0);
  EXPECT_NEAR(p.a, 0.0, 0.002);
  EXPECT_NEAR(p.b, 0.0, 0.002);
}

TEST(FloorFit, FallsBackWhenNoFloorIsVisible) {
  std::vector<std::uint16_t> raw(kPixels, kRawNoReading);
  const DepthModel m(DeviceConstants{});
  const RobotRays rays(m, MountConfig{});
  FloorFitter fitter{FloorConfig{}};
  const FloorPlane p = fitter.fit(raw.data(), m, rays);
  EXPECT_FALSE(p.fitted);
  EXPECT_EQ(p.fallback, FloorFallback::kTooLittleFloor);
  EXPECT_EQ(p.c_mm, 0.0f);
}

TEST(FloorFit, RefusesAFloorBeyondTheAllowedCorrection) {
  Scene s = floor_scene(14.5, 0.0, 215.0);  // 40 mm lower than configured... plus a tight limit
  Rendered r;
  std::mt19937 rng(5);
  render_depth(s, r.raw.data(), rng);
  const DepthModel m(DeviceConstants{});
  const RobotRays rays(m, MountConfig{});
  FloorConfig fc;
  fc.max_offset_mm = 20.0;
  FloorFitter fitter(fc);
  const FloorPlane p = fitter.fit(r.raw.data(), m, rays);
  EXPECT_FALSE(p.fitted);
  EXPECT_EQ(p.fallback, FloorFallback::kOffsetTooFar);
  fc.enabled = false;
  FloorFitter off(fc);
  EXPECT_FALSE(off.fit(r.raw.data(), m, rays).fitted);
}

}  // namespace
}  // namespace kp
