// The fast paths (candidate pass, runs, per-cluster run statistics, per-cluster slices) against the
// straightforward reference on the speed benchmark's frames: same mask, same clusters, same classes,
// positions within 0.01 mm.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <map>
#include <random>
#include <vector>

#include "kp/config.hpp"
#include "kp/pipeline.hpp"
#include "kp/scene_render.hpp"
#include "reference_pipeline.hpp"
#include "speed/speed_frames.hpp"

namespace kp {
namespace {

TEST(ReferenceEquivalence, FastPathsMatchTheStraightforwardImplementation) {
  const auto frames = speed_frames(KP_REAL_KINECT_DIR, KP_SOURCE_DIR "/tests/data");
  ASSERT_EQ(frames.size(), speed_frame_names().size());
  for (const SpeedFrame& f : frames) {
    SCOPED_TRACE(f.name);
    Pipeline p(f.cfg);
    const FrameResult& r = p.process(f.raw.data(), 0, f.pose);
    const ReferenceFrame ref = reference_frame(f.raw.data(), f.cfg, r.floor, f.pose, r.attitude.aimed);

    // mask and vertices
    int mask_diff = 0, kept = 0;
    float max_vertex_err = 0.0f;
    for (int i = 0; i < kPixels; ++i) {
      const auto k = static_cast<std::size_t>(i);
      mask_diff += (p.mask()[k] != 0) != (ref.mask[k] != 0);
      if (!ref.mask[k] || !p.mask()[k]) continue;
      ++kept;
      const Vertex a = p.vertices().at(i), &b = ref.vertices[k];
      max_vertex_err = std::max({max_vertex_err, std::fabs(a.x_mm - b.x_mm), std::fabs(a.y_mm - b.y_mm),
                                 std::fabs(a.h_mm - b.h_mm), std::fabs(a.depth_mm - b.depth_mm)});
    }
    EXPECT_EQ(mask_diff, 0);
    EXPECT_EQ(static_cast<std::uint32_t>(kept), r.filter.kept);
    EXPECT_GT(kept, 5000);  // busy frames
    EXPECT_EQ(max_vertex_err, 0.0f);
    for (int b = 0; b < kBorders; ++b) {
      EXPECT_EQ(r.filter.walls[b].found, ref.walls[b].found) << kBorderNames[b];
      EXPECT_NEAR(r.filter.walls[b].offset_mm, ref.walls[b].offset_mm, 1e-3) << kBorderNames[b];
    }

    // the same partition of the mask, cluster for cluster (both in order of their first pixel)
    const Labeler& l = p.labeler();
    ASSERT_EQ(l.clusters().size(), ref.clusters.size());
    std::vector<int> fast(kPixels, -1);
    for (const kp::Run& run : l.runs())
      for (int u = run.begin; u < run.end; ++u)
        fast[static_cast<std::size_t>(run.row * kWidth + u)] = static_cast<int>(run.label);
    int label_diff = 0;
    for (int i = 0; i < kPixels; ++i)
      label_diff += fast[static_cast<std::size_t>(i)] != ref.label[static_cast<std::size_t>(i)];
    EXPECT_EQ(label_diff, 0);
    for (std::size_t c = 0; c < ref.clusters.size(); ++c) {
      const Cluster &a = l.clusters()[c], &b = ref.clusters[c];
      ASSERT_EQ(a.pixels, b.pixels) << "cluster " << c;
      EXPECT_EQ(a.min_h_mm, b.min_h_mm);
      EXPECT_EQ(a.max_h_mm, b.max_h_mm);
      EXPECT_EQ(a.min_x_mm, b.min_x_mm);
      EXPECT_EQ(a.max_y_mm, b.max_y_mm);
      EXPECT_EQ(a.upper_extent_mm(), b.upper_extent_mm());
      EXPECT_EQ(a.nearest_x_mm, b.nearest_x_mm);  // the first vertex nearest to the robot, exactly
      EXPECT_EQ(a.nearest_y_mm, b.nearest_y_mm);
      EXPECT_EQ(a.up_min_t, b.up_min_t);
      EXPECT_EQ(a.up_max_t, b.up_max_t);
      EXPECT_NEAR(a.mean_x(), b.mean_x(), 0.01);
      EXPECT_NEAR(a.mean_y(), b.mean_y(), 0.01);
    }

    // the classifier on the reference's clusters: same classes, positions within 0.01 mm
    Classifier c(f.cfg.classify, f.cfg.device.depth_scale_cm, f.cfg.label.max_clusters);
    std::array<Detection, kMaxDetections> dets{};
    ClassifyStats st;
    VertexImage ref_vertices;
    for (int i = 0; i < kPixels; ++i) ref_vertices.set(i, ref.vertices[static_cast<std::size_t>(i)]);
    const std::size_t n = c.classify(ref.runs, ref.clusters, ref_vertices, f.pose, dets, st);
    ASSERT_EQ(n, r.count);
    EXPECT_GT(n, 0u);
    for (std::size_t k = 0; k < n; ++k) {
      EXPECT_EQ(dets[k].cls, r.detections[k].cls) << k;
      EXPECT_NEAR(dets[k].robot_x_mm, r.detections[k].robot_x_mm, 0.01) << k;
      EXPECT_NEAR(dets[k].robot_y_mm, r.detections[k].robot_y_mm, 0.01) << k;
      EXPECT_NEAR(dets[k].height_mm, r.detections[k].height_mm, 0.01) << k;
    }
  }
}

// The field test against the reference where it is hardest: border walls and elements touching them, with
// pose errors that put the faces anywhere in the search range (up to its ends) or out of it, with and without
// the wall search; and without a pose (where the filter applies the window test in its vertex pass).
TEST(ReferenceEquivalence, PixelsNearBordersGetTheFullFieldTest) {
  Scene s;
  s.pose = {2300, 1500, 0.6f};  // looking at the x = 3000 and y = 2100 walls
  add_border_walls(s);
  add_element(s, ElementClass::kPawn, 2880, 1700);
  add_element(s, ElementClass::kPawn, 2700, 1980);
  add_element(s, ElementClass::kKing, 2500, 1800);
  std::vector<std::uint16_t> raw(kPixels);
  std::mt19937 rng(5);
  render_depth(s, raw.data(), rng);
  int faces = 0;
  for (const bool walls : {true, false}) {
    for (const float err : {-170.0f, -149.0f, -100.0f, -40.0f, 0.0f, 35.0f, 90.0f, 146.0f, 152.0f, 180.0f}) {
      SCOPED_TRACE(testing::Message() << "walls " << walls << " pose error " << err << " mm");
      Config cfg;
      cfg.field.walls_enabled = walls;
      Pose2D reported = s.pose;
      reported.x_mm -= err;  // the far walls appear err mm inside (or outside) where the pose puts them
      reported.y_mm -= err;
      Pipeline p(cfg);
      const FrameResult& r = p.process(raw.data(), 0, reported);
      const ReferenceFrame ref = reference_frame(raw.data(), cfg, r.floor, reported, r.attitude.aimed);
      int mask_diff = 0, kept = 0;
      for (int i = 0; i < kPixels; ++i) {
        const auto k = static_cast<std::size_t>(i);
        mask_diff += (p.mask()[k] != 0) != (ref.mask[k] != 0);
        kept += ref.mask[k] != 0;
      }
      EXPECT_EQ(mask_diff, 0);
      EXPECT_EQ(static_cast<std::uint32_t>(kept), r.filter.kept);
      EXPECT_GT(kept, 500);
      for (int b = 0; b < kBorders; ++b) {
        EXPECT_EQ(r.filter.walls[b].found, ref.walls[b].found) << kBorderNames[b];
        EXPECT_NEAR(r.filter.walls[b].offset_mm, ref.walls[b].offset_mm, 1e-3) << kBorderNames[b];
        faces += r.filter.walls[b].found;
      }
    }
  }
  EXPECT_GT(faces, 10);  // the faces were found for most pose errors
  Config cfg;            // no pose: the robot-frame window alone
  Pipeline p(cfg);
  const FrameResult& r = p.process(raw.data(), 0, std::nullopt);
  const ReferenceFrame ref = reference_frame(raw.data(), cfg, r.floor, std::nullopt, r.attitude.aimed);
  int mask_diff = 0;
  for (int i = 0; i < kPixels; ++i)
    mask_diff += (p.mask()[static_cast<std::size_t>(i)] != 0) != (ref.mask[static_cast<std::size_t>(i)] != 0);
  EXPECT_EQ(mask_diff, 0);
  EXPECT_GT(r.filter.kept, 500u);
}

}  // namespace
}  // namespace kp
