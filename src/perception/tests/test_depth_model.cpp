// Unit tests of stage 1: the paper's depth model against hand-computed values.
#include <gtest/gtest.h>

#include "kp/depth_model.hpp"

namespace kp {
namespace {

TEST(DepthModel, PaperConstantsGiveHandComputedDepths) {
  const DepthModel m(DeviceConstants{});
  EXPECT_NEAR(m.depth_mm(600), 344000.0 / 490.0, 1e-3);  // 702.04 mm
  EXPECT_NEAR(m.depth_mm(752), 1017.751, 1e-2);          // the centre-pixel anchor of eurobot-2011.md
  EXPECT_NEAR(m.depth_mm(900), 1810.526, 1e-2);          // table in kinect-v1.md: 1.811 m
  EXPECT_NEAR(m.depth_mm(1000), 3822.22, 1e-1);          // 3.822 m (inside the default 4 m range)
}

TEST(DepthModel, InvalidRawValuesGiveZero) {
  const DepthModel m(DeviceConstants{});
  EXPECT_EQ(m.depth_mm(2047), 0.0f);  // no reading
  EXPECT_EQ(m.depth_mm(1090), 0.0f);  // infinite
  EXPECT_EQ(m.depth_mm(1200), 0.0f);  // beyond the offset
  EXPECT_EQ(m.depth_mm(300), 0.0f);   // 435 mm: nearer than the 500 mm minimum
  EXPECT_EQ(m.depth_mm(1010), 0.0f);  // 4300 mm: beyond the 4 m maximum
}

TEST(DepthModel, CameraFrameConventions) {
  const DepthModel m(DeviceConstants{});
  const Vec3f c = m.camera_point(320, 240, 600);
  EXPECT_NEAR(c.x, 0.0f, 1e-4);
  EXPECT_NEAR(c.y, 0.0f, 1e-4);
  EXPECT_NEAR(c.z, -702.04f, 1e-2);               // looking along -Z
  const Vec3f r = m.camera_point(420, 140, 600);  // right of and above the centre
  EXPECT_NEAR(r.x, 100.0 * 702.04 / 560.0, 1e-2);
  EXPECT_NEAR(r.y, 100.0 * 702.04 / 560.0, 1e-2);
}

TEST(DepthModel, MirroredDriverFlipsColumns) {
  DeviceConstants c;
  c.mirrored = true;
  const DepthModel m(c);
  EXPECT_NEAR(m.camera_ray(0, 240).x, (639.0 - 320.0) / 560.0, 1e-6);
}

TEST(DepthModel, PerDeviceConstantsAndInverse) {
  DeviceConstants c;
  c.depth_scale_cm = 35000;
  c.depth_offset_raw = 1092;
  c.focal_px = 580;
  const DepthModel m(c);
  EXPECT_NEAR(m.depth_mm(700), 350000.0 / 392.0, 1e-2);
  EXPECT_NEAR(m.raw_for_depth(m.depth_mm(700)), 700.0, 1e-3);
  EXPECT_NEAR(m.camera_ray(320 + 58, 240).x, 0.1, 1e-6);
}

}  // namespace
}  // namespace kp
