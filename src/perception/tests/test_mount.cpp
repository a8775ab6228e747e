// Unit tests of stage 2: mount compensation against the paper's anchors and hand-rotated points.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "kp/mount.hpp"

namespace kp {
namespace {

constexpr int idx(int u, int v) {
  return v * kWidth + u;
}

TEST(Mount, CentrePixelSeesTheFloor986mmAhead) {
  const DepthModel m(DeviceConstants{});
  const RobotRays rays(m, MountConfig{});
  const Vec3f p = rays.point(idx(320, 240), m.depth_mm(752));
  // D = 1017.75 mm along an axis 14.5 degrees down from 255 mm: x = D cos, z = 255 - D sin
  EXPECT_NEAR(p.x, 1017.751 * std::cos(14.5 * std::numbers::pi / 180), 0.05);
  EXPECT_NEAR(p.x, 986.0, 1.0);
  EXPECT_NEAR(p.y, 0.0, 1e-3);
  EXPECT_NEAR(p.z, 0.0, 0.5);
}

TEST(Mount, ColumnsRightOfCentreAreOnTheRobotsRightAndUpperRowsSeeFarther) {
  const DepthModel m(DeviceConstants{});
  const RobotRays rays(m, MountConfig{});
  EXPECT_LT(rays.ray(idx(420, 240)).y, 0.0f);
  EXPECT_GT(rays.ray(idx(220, 240)).y, 0.0f);
  // floor distance along a row: t = -origin.z / ray.z
  auto floor_x = [&](int v) {
    const Vec3f& r = rays.ray(idx(320, v));
    return -rays.origin().z / r.z * r.x;
  };
  EXPECT_GT(floor_x(150), floor_x(240));
  EXPECT_GT(floor_x(240), floor_x(400));
}

TEST(Mount, RotatedFloorPointByHand) {
  // Level camera 100 mm high: pixel row 240 + 56 looks down by atan(0.1); at D = 1000 it is 100 mm lower.
  MountConfig mc;
  mc.pitch_deg = 0.0;
  mc.height_mm = 100.0;
  const DepthModel m(DeviceConstants{});
  const RobotRays rays(m, mc);
  const Vec3f p = rays.point(idx(320, 296), 1000.0f);
  EXPECT_NEAR(p.x, 1000.0, 1e-3);
  EXPECT_NEAR(p.z, 0.0, 1e-3);
  // Pitched down 30 degrees: the optical axis point at D hits (D cos30, 0, h - D sin30).
  mc.pitch_deg = 30.0;
  mc.height_mm = 500.0;
  const RobotRays r30(m, mc);
  const Vec3f q = r30.point(idx(320, 240), 1000.0f);
  EXPECT_NEAR(q.x, 866.025, 1e-2);
  EXPECT_NEAR(q.z, 0.0, 1e-2);
}

TEST(Mount, RollYawAndOffsets) {
  const DepthModel m(DeviceConstants{});
  MountConfig mc;
  mc.pitch_deg = 0.0;
  mc.roll_deg = 10.0;  // left side up: a point to the camera's right drops
  const RobotRays roll(m, mc);
  EXPECT_LT(roll.ray(idx(600, 240)).z, 0.0f);
  mc.roll_deg = 0.0;
  mc.yaw_deg = 90.0;  // looking left
  mc.forward_mm = 120.0;
  mc.lateral_mm = -40.0;
  const RobotRays yaw(m, mc);
  const Vec3f p = yaw.point(idx(320, 240), 1000.0f);
  EXPECT_NEAR(p.x, 120.0, 1e-2);
  EXPECT_NEAR(p.y, 960.0, 1e-2);
  EXPECT_NEAR(p.z, 255.0, 1e-2);
}

}  // namespace
}  // namespace kp
