// Unit tests of the pose log: interpolation, heading wrap, clamping, timestamp wrap, malformed lines.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "kp/pose_log.hpp"

namespace kp {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(PoseLog, InterpolatesLinearlyAndAlongTheShorterArc) {
  PoseLog log;
  std::string err;
  ASSERT_TRUE(
      log.parse("device_timestamp,x_mm,y_mm,heading_deg\n1000,0,0,350\n3000,200,-100,10\n", "p.csv", err))
      << err;
  const auto p = log.at(2000);
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->x_mm, 100, 1e-3);
  EXPECT_NEAR(p->y_mm, -50, 1e-3);
  EXPECT_NEAR(std::remainder(p->heading_rad, 2 * std::numbers::pi), 0.0, 1e-5);  // 350 -> 10 passes 0
  EXPECT_NEAR(log.at(0)->x_mm, 0, 1e-6);                                         // before the log: first pose
  EXPECT_NEAR(log.at(99999)->x_mm, 200, 1e-6);                                   // after: last
}

TEST(PoseLog, TimestampsWrapAt32Bits) {
  PoseLog log;
  std::string err;
  ASSERT_TRUE(log.parse("4294960000,0,0,0\n2000,100,0,0\n", "p.csv", err)) << err;
  TimestampUnwrapper u;
  EXPECT_EQ(u.unwrap(4294960000u), 4294960000ll);
  const std::int64_t t = u.unwrap(1000u);  // wrapped
  EXPECT_EQ(t, 4294967296ll + 1000);
  const auto p = log.at(t);
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->x_mm, 100.0 * (7296.0 + 1000.0) / (7296.0 + 2000.0), 1e-2);
}

TEST(PoseLog, MalformedLinesNameFileAndLine) {
  PoseLog log;
  std::string err;
  EXPECT_FALSE(log.parse("1000,0,0,0\n2000,abc,0,0\n", "p.csv", err));
  EXPECT_NE(err.find("p.csv:2:"), std::string::npos) << err;
  EXPECT_FALSE(log.parse("2000,0,0,0\n1000,0,0,0\n", "p.csv", err));
  EXPECT_NE(err.find("p.csv:2: timestamp goes backwards"), std::string::npos) << err;
  EXPECT_FALSE(log.parse("# nothing\n", "p.csv", err));
  EXPECT_NE(err.find("no poses"), std::string::npos);
}

TEST(PoseArg, ParsesAndRejects) {
  Pose2D p;
  std::string err;
  ASSERT_TRUE(parse_pose_arg("1500,150,90", p, err));
  EXPECT_NEAR(p.heading_rad, 90 * kDeg, 1e-6);
  EXPECT_FALSE(parse_pose_arg("1500,150", p, err));
  EXPECT_FALSE(parse_pose_arg("1500,150,abc", p, err));
  EXPECT_FALSE(parse_pose_arg("1500,150,720", p, err));
}

}  // namespace
}  // namespace kp
