// The pictures: a PNG reads back as written; the labels' font; a detection's outline is drawn around where
// it is; the map puts a detection at its field position.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <string>

#include "kp/frame_pictures.hpp"
#include "kp/picture.hpp"
#include "kp/scene_render.hpp"

namespace kp {
namespace {

TEST(Pictures, APngReadsBackAsWritten) {
  RgbImage im(37, 21, {10, 20, 30});
  draw_line(im, 0, 0, 36, 20, {250, 0, 0});
  draw_text(im, 2, 2, "KP", {0, 255, 0});
  const std::string path =
      (std::filesystem::temp_directory_path() / ("kp_pic_" + std::to_string(::getpid()) + ".png")).string();
  std::string err;
  ASSERT_TRUE(write_png(path, im, err)) << err;
  RgbImage back;
  ASSERT_TRUE(read_png(path, back, err)) << err;
  EXPECT_EQ(back.width, 37);
  EXPECT_EQ(back.height, 21);
  EXPECT_EQ(back.rgb, im.rgb);
  std::filesystem::remove(path);
  EXPECT_FALSE(write_png("/nonexistent/dir/x.png", im, err));
  EXPECT_NE(err.find("cannot write"), std::string::npos) << err;
}

TEST(Pictures, TheFontDrawsLettersAndABoxForTheRest) {
  RgbImage k(6, 7), box(6, 7);
  draw_text(k, 0, 0, "K", {255, 255, 255});
  draw_text(box, 0, 0, "#", {255, 255, 255});
  EXPECT_EQ(k.at(0, 0), (Rgb{255, 255, 255}));  // K's stem
  EXPECT_EQ(k.at(2, 0), (Rgb{0, 0, 0}));
  EXPECT_EQ(box.at(2, 0), (Rgb{255, 255, 255}));  // the box's top
  EXPECT_EQ(box.at(2, 3), (Rgb{0, 0, 0}));
}

TEST(Pictures, TheMapPutsAFieldPointWhereItIs) {
  double u = 0, v = 0;
  field_to_map(0.0, 0.0, u, v);  // the field's corner (0, 0): 200 mm in from the left and the bottom
  EXPECT_DOUBLE_EQ(u, 40.0);
  EXPECT_DOUBLE_EQ(v, 460.0);
  field_to_map(3000.0, 2100.0, u, v);
  EXPECT_DOUBLE_EQ(u, 640.0);
  EXPECT_DOUBLE_EQ(v, 40.0);
}

// The demo scene through the pipeline: each detection's outline, in its class's colour, is around the pixel
// of its centre at half its height, on all four sides; on the map its disc is at its field position.
TEST(Pictures, EachDetectionIsOutlinedWhereItIsAndMappedWhereItStands) {
  const Scene scene = demo_scene(1);
  std::vector<std::uint16_t> raw(kPixels);
  std::mt19937 rng(1);
  render_depth(scene, raw.data(), rng);
  PipelineConfig cfg;
  cfg.mount = scene.mount;
  Pipeline p(cfg);
  const FrameResult& r = p.process(raw.data(), 2000000, scene.pose);
  ASSERT_GE(r.count, 5u);
  RgbImage det, map;
  draw_detections(raw.data(), p, r, det);
  draw_field_map(p, r, map);
  for (const Detection& d : r.view()) {
    const auto uv = project_to_image(p, r, Eigen::Vector3d(d.robot_x_mm, d.robot_y_mm, 0.5 * d.height_mm));
    ASSERT_TRUE(uv.has_value());
    const double u = uv->x(), v = uv->y();
    const Rgb c = class_colour(d.cls);
    const int cu = static_cast<int>(std::lround(u)), cv = static_cast<int>(std::lround(v));
    // walking out from the centre in each direction meets the outline's colour before the image's edge (all
    // four sides for an element; a robot's box may reach out of the image, two sides at least)
    int sides = 0;
    for (const auto& [du, dv] : {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
      bool met = false;
      for (int k = 0; !met && det.inside(cu + k * du, cv + k * dv); ++k)
        met = det.at(cu + k * du, cv + k * dv) == c;
      sides += met ? 1 : 0;
    }
    EXPECT_GE(sides, d.cls == ElementClass::kRobot ? 2 : 4) << class_name(d.cls) << " at " << u << ", " << v;
    double mu = 0, mv = 0;
    field_to_map(d.field_x_mm, d.field_y_mm, mu, mv);
    EXPECT_EQ(map.at(static_cast<int>(std::lround(mu)), static_cast<int>(std::lround(mv))), c)
        << class_name(d.cls);
  }
}

}  // namespace
}  // namespace kp
