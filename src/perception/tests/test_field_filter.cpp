// Unit tests of stage 3b: the validity test keeps objects on the field and nothing else.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "kp/field_filter.hpp"
#include "kp/scene_render.hpp"

namespace kp {
namespace {

struct Fixture {
  DepthModel model{DeviceConstants{}};
  RobotRays rays{model, MountConfig{}};
  std::vector<std::uint16_t> raw = std::vector<std::uint16_t>(kPixels);
  std::vector<std::uint8_t> mask = std::vector<std::uint8_t>(kPixels);
  VertexImage vtx;
  void render(const Scene& s) {
    std::mt19937 rng(1);
    render_depth(s, raw.data(), rng);
  }
  std::vector<MaskRow> bits = std::vector<MaskRow>(kHeight);
  FilterStats run(const FieldFilterConfig& c, const std::optional<Pose2D>& pose) {
    const FilterStats st =
        filter_field({raw.data(), model, rays, FloorPlane{}, pose}, c, {bits.data(), vtx, mask.data()});
    // the row bitsets are the mask bytes, bit for byte
    int differ = 0;
    for (int i = 0; i < kPixels; ++i) {
      const std::uint64_t word =
          bits[static_cast<std::size_t>(i / kWidth)][static_cast<std::size_t>(i % kWidth / 64)];
      differ += ((word >> (i % 64)) & 1) != mask[static_cast<std::size_t>(i)];
    }
    EXPECT_EQ(differ, 0);
    return st;
  }
};

const Pose2D kPose{1500, 300, 1.5707963f};  // at the red-side border, looking along +y

TEST(FieldFilter, FloorIsDroppedAndAPawnIsKeptWithItsHeights) {
  Fixture f;
  Scene s;
  s.pose = kPose;
  add_element(s, ElementClass::kPawn, 1500, 1300);
  f.render(s);
  const FilterStats st = f.run(FieldFilterConfig{}, kPose);
  EXPECT_GT(st.valid_depth, 100000u);  // rows beyond 4 m and nearer than 0.5 m have none
  EXPECT_GT(st.kept, 1000u);
  float max_h = 0;
  for (int i = 0; i < kPixels; ++i) {
    if (!f.mask[static_cast<std::size_t>(i)]) continue;
    const Vertex v = f.vtx.at(i);
    max_h = std::max(max_h, v.h_mm);
    EXPECT_GT(v.h_mm, 15.0f);
    EXPECT_LE(std::hypot(v.x_mm - 1000.0f, v.y_mm), 112.0f);  // on the pawn (side or top), 1000 mm ahead
  }
  EXPECT_NEAR(max_h, 50.0f, 3.0f);
}

TEST(FieldFilter, OutsideTheFieldAndAboveTheLimitAreDropped) {
  Fixture f;
  Scene s;
  s.pose = kPose;
  add_element(s, ElementClass::kPawn, 1500, 1300);
  add_element(s, ElementClass::kPawn, 1500, 2400);     // behind the far border: outside the field
  s.boxes.push_back({1100, 1300, 60, 60, 0, 800, 0});  // a tall post: only its part below 360 mm is kept
  f.render(s);
  f.run(FieldFilterConfig{}, kPose);
  for (int i = 0; i < kPixels; ++i) {
    if (!f.mask[static_cast<std::size_t>(i)]) continue;
    const Vertex v = f.vtx.at(i);
    EXPECT_LT(v.x_mm, 2100.0f - 300.0f - 40.0f + 1.0f);  // field y 2100 - margin, in robot x
    EXPECT_LE(v.h_mm, 360.0f);
  }
}

TEST(FieldFilter, WithoutAPoseTheRobotFrameRangeApplies) {
  Fixture f;
  Scene s;
  s.pose = kPose;
  add_element(s, ElementClass::kPawn, 1500, 1300);  // 1000 mm ahead
  add_element(s, ElementClass::kPawn, 1500, 2000);  // 1700 mm ahead
  f.render(s);
  FieldFilterConfig c;
  c.no_pose_max_range_mm = 1300;
  f.run(c, std::nullopt);
  int far = 0, near = 0;
  for (int i = 0; i < kPixels; ++i) {
    if (!f.mask[static_cast<std::size_t>(i)]) continue;
    (f.vtx.at(i).x_mm > 1300 ? far : near)++;
  }
  EXPECT_EQ(far, 0);
  EXPECT_GT(near, 1000);
}

TEST(FieldFilter, SelfMaskAndStaticMapRemoveTheirBoxes) {
  Fixture f;
  Scene s;
  s.pose = kPose;
  add_element(s, ElementClass::kPawn, 1500, 1300);
  add_element(s, ElementClass::kPawn, 1800, 1500);
  f.render(s);
  FieldFilterConfig c;
  c.self_mask.push_back({850, 1150, -150, 150, 0, 400});     // the pawn 1000 mm ahead is "our gripper's"
  c.static_map.push_back({1700, 1900, 1400, 1600, 0, 100});  // field-frame box around the other
  const FilterStats st = f.run(c, kPose);
  EXPECT_GT(st.self_masked, 1000u);
  EXPECT_GT(st.static_masked, 500u);
  EXPECT_EQ(st.kept, 0u);
}

TEST(FieldFilter, WallFacesAreFoundWhereThePoseErrorPutsThem) {
  Fixture f;
  Scene s;
  s.pose = {1500, 1200, 1.5707963f};  // 900 mm from the y = 2100 wall, looking at it
  add_border_walls(s);
  add_element(s, ElementClass::kPawn, 1500, 1950);  // touching that wall
  f.render(s);
  for (float err : {0.0f, 60.0f, -60.0f}) {
    Pose2D reported = s.pose;
    reported.y_mm += err;  // the pose puts us 60 mm too far in: the face appears 60 mm outside, and back
    const FilterStats st = f.run(FieldFilterConfig{}, reported);
    ASSERT_TRUE(st.walls[3].found) << err;
    EXPECT_NEAR(st.walls[3].offset_mm, -err, 4.0f);  // one raw step is 4 mm at 1 m
    EXPECT_FALSE(st.walls[0].found);                 // the x = 0 wall is out of view
    EXPECT_GT(st.wall_masked, 0u);
    for (int i = 0; i < kPixels;
         ++i) {  // nothing is kept within 20 mm of the face, all of the pawn's front is
      if (!f.mask[static_cast<std::size_t>(i)]) continue;
      EXPECT_LT(f.vtx.at(i).x_mm, 2100.0f - 1200.0f - 20.0f + 1.0f);
    }
    EXPECT_GT(st.kept, 1000u);
  }
}

// The candidate pass skips blocks of 32 pixels whose raw values all lie outside a per-row window; the mask
// must still be exactly the per-pixel test. Pixels are placed just around the height limits (and on the
// floor), for camera heights below and above the limits and with roll, pitch and a tilted fitted floor.
TEST(FieldFilter, TheRawWindowNeverDropsAPixelThePerPixelTestKeeps) {
  struct Case {
    double height_mm, pitch_deg, roll_deg;
    FloorPlane floor;
  };
  const Case cases[] = {{255, 14.5, 0, {}},
                        {330, 20, 2.5, {0.01f, -0.02f, 4.0f, true}},
                        {450, 30, -3, {-0.015f, 0.01f, -6.0f, true}},
                        {10, 2, 1, {}}};  // below the floor margin: the window's other signs
  std::mt19937 rng(7);
  for (const Case& c : cases) {
    SCOPED_TRACE(c.height_mm);
    DepthModel model{DeviceConstants{}};
    MountConfig mc;
    mc.height_mm = c.height_mm;
    mc.pitch_deg = c.pitch_deg;
    mc.roll_deg = c.roll_deg;
    const RobotRays rays(model, mc);
    const PixelGeometry g(model, rays, c.floor);
    FieldFilterConfig cfg;
    cfg.no_pose_max_range_mm = 1e6;
    cfg.no_pose_half_width_mm = 1e6;
    const auto lo = static_cast<float>(cfg.floor_margin_mm), hi = static_cast<float>(cfg.max_height_mm);
    std::vector<std::uint16_t> raw(kPixels, kRawNoReading);
    std::uniform_real_distribution<float> near(-3.0f, 3.0f), any(0.0f, 1.0f);
    std::normal_distribution<float> floor_noise(0.0f, 4.0f);
    for (int v = 0; v < kHeight; ++v) {
      for (int u = 0; u < kWidth; ++u) {
        const float pick = any(rng);
        const float h = pick < 0.9f ? floor_noise(rng) : (pick < 0.95f ? lo : hi) + near(rng);
        const float rise = g.rise(u, v);  // height per mm of depth along the ray
        if (std::fabs(rise) < 1e-4f) continue;
        const float d = (h - g.h0) / rise;
        if (d < 500.0f || d > 4000.0f) continue;
        const double q = std::round(model.raw_for_depth(d)) + (any(rng) < 0.5f ? 0 : 1);
        raw[static_cast<std::size_t>(v * kWidth + u)] = static_cast<std::uint16_t>(q);
      }
    }
    std::vector<std::uint8_t> mask(kPixels);
    VertexImage vtx;
    std::vector<MaskRow> bits(kHeight);
    const FilterStats st =
        filter_field({raw.data(), model, rays, c.floor, std::nullopt}, cfg, {bits.data(), vtx, mask.data()});
    int differ = 0, kept = 0, valid = 0;
    for (int i = 0; i < kPixels; ++i) {
      const std::uint16_t q = raw[static_cast<std::size_t>(i)];
      valid += q >= model.raw_valid_min() && q <= model.raw_valid_max();
      const float d = model.depth_mm(q);
      const Vertex p = g.vertex(i % kWidth, i / kWidth, d);
      const bool keep = d > 0.0f && p.h_mm > lo && p.h_mm <= hi && p.x_mm > 0.0f;
      kept += keep;
      differ += keep != (mask[static_cast<std::size_t>(i)] != 0);
    }
    EXPECT_EQ(differ, 0);
    EXPECT_EQ(st.kept, static_cast<std::uint32_t>(kept));
    EXPECT_EQ(st.valid_depth, static_cast<std::uint32_t>(valid));
    EXPECT_GT(kept, 1000);
  }
}

}  // namespace
}  // namespace kp
