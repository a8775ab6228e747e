// End-to-end: rendered dumps with known elements, noise and mount error, through the whole pipeline.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "kp/config.hpp"
#include "kp/pipeline.hpp"
#include "kp/scene_render.hpp"
#include "kp/scene_sets.hpp"
#include "kp/scoring.hpp"

namespace kp {
namespace {

Scene paper_like_scene(const std::vector<ElementClass>& classes, unsigned seed, float min_range = 700.0f,
                       float max_range = 2800.0f) {
  return place_elements(classes, seed, min_range, max_range);
}

struct Totals {
  std::uint32_t truths = 0, matched = 0, class_correct = 0, false_positives = 0;
  std::vector<float> errors;
  void add(const FrameScore& f) {
    truths += f.truths;
    matched += f.matched;
    class_correct += f.class_correct;
    false_positives += f.false_positives;
    errors.insert(errors.end(), f.position_errors_mm.begin(), f.position_errors_mm.end());
  }
  float median_error() {
    std::sort(errors.begin(), errors.end());
    return errors.empty() ? 0.0f : errors[errors.size() / 2];
  }
};

// A set of scenes to render and score: the elements, the sensor's true mount, how many scenes and frames,
// the elements' range (mm) and the disparity noise (raw).
struct SetRun {
  const std::vector<ElementClass>& classes;
  MountConfig true_mount;
  int scenes, frames;
  float min_range = 700.0f, max_range = 2800.0f;
  double sigma = 0.9;
};

// One cluster's verdict on a line, for a failing test's output.
void print_verdict(const ClusterVerdict& v) {
  std::printf("  %s px %u h %.0f-%.0f ext %.0fx%.0f fitpts %u r %.1f rms %.1f/%.1f at (%.0f, %.0f)\n",
              std::string(verdict_name(v.verdict)).c_str(), v.pixels, v.min_h_mm, v.max_h_mm, v.extent_x_mm,
              v.extent_y_mm, v.fit_points, v.radius_mm, v.rms_mm, v.max_rms_mm, v.x_mm, v.y_mm);
}

// With KP_DEBUG_MISSES set: every missed element and the verdicts of the clusters near it.
void print_misses(const Scene& s, const FrameScore& fs, const Pipeline& p) {
  for (std::size_t i = 0; i < s.truth.size(); ++i) {
    if (fs.match_of_truth[i] >= 0) continue;
    const float rx = s.truth[i].x_mm - s.pose.x_mm, ry = s.truth[i].y_mm - s.pose.y_mm;  // heading 0
    std::printf("miss at robot (%.0f, %.0f):\n", rx, ry);
    for (const ClusterVerdict& v : p.classifier().verdicts())
      if (std::hypot(v.x_mm - rx, v.y_mm - ry) < 700) print_verdict(v);
  }
}

Totals run_set(const SetRun& run, const Config& cfg) {
  Totals t;
  Pipeline p(cfg);
  std::vector<std::uint16_t> raw(kPixels);
  for (int k = 0; k < run.scenes; ++k) {
    Scene s = paper_like_scene(run.classes, 100u + static_cast<unsigned>(k), run.min_range, run.max_range);
    s.mount = run.true_mount;
    s.noise_sigma_raw = run.sigma;
    if (std::getenv("KP_REALISTIC")) s.effects = kinect_v1_effects();
    std::mt19937 rng(7u + static_cast<unsigned>(k));
    for (int f = 0; f < run.frames; ++f) {
      render_depth(s, raw.data(), rng);
      const FrameResult& r = p.process(raw.data(), 0, s.pose);
      const FrameScore fs = score_frame(r.view(), s.truth);
      t.add(fs);
      if (std::getenv("KP_DEBUG_MISSES")) print_misses(s, fs, p);
    }
  }
  return t;
}

MountConfig mount_off() {
  MountConfig m;  // configured: 14.5 deg, 0, 255 mm; the real mount differs by tenths of a degree and mm
  m.pitch_deg = 14.9;
  m.roll_deg = -0.3;
  m.height_mm = 259.0;
  return m;
}

const std::vector<ElementClass> kTenPawns(10, ElementClass::kPawn);
const std::vector<ElementClass> kEightPawnsTwoKings = {
    ElementClass::kPawn, ElementClass::kPawn, ElementClass::kPawn, ElementClass::kPawn, ElementClass::kPawn,
    ElementClass::kPawn, ElementClass::kPawn, ElementClass::kPawn, ElementClass::kKing, ElementClass::kKing};
const std::vector<ElementClass> kKingsAndStacks = {ElementClass::kKing, ElementClass::kKing,
                                                   ElementClass::kKingOnPawn, ElementClass::kKingOnTwoPawns,
                                                   ElementClass::kTwoPawns};

TEST(E2ESynthetic, PaperTestsAllFoundWithExactMount) {
  for (const auto* set : {&kTenPawns, &kEightPawnsTwoKings, &kKingsAndStacks}) {
    Totals t = run_set({*set, MountConfig{}, 3, 2}, Config{});
    EXPECT_EQ(t.matched, t.truths);
    EXPECT_EQ(t.class_correct, t.truths);
    EXPECT_EQ(t.false_positives, 0u);
    EXPECT_LT(t.median_error(), 10.0f);
  }
}

TEST(E2ESynthetic, PaperTestsAllFoundWithTheMountOffByTenthsOfADegree) {
  for (const auto* set : {&kTenPawns, &kEightPawnsTwoKings, &kKingsAndStacks}) {
    Totals t = run_set({*set, mount_off(), 3, 2}, Config{});
    EXPECT_EQ(t.matched, t.truths);
    EXPECT_EQ(t.class_correct, t.truths);
    EXPECT_EQ(t.false_positives, 0u);
    EXPECT_LT(t.median_error(), 12.0f);
  }
}

// Why the floor is fitted: with the paper's fixed mount the same error floods or sinks far elements.
TEST(E2ESynthetic, WithoutTheFloorFitHalfADegreeLosesElements) {
  MountConfig m;
  m.pitch_deg = 15.0;  // 0.5 degree more than configured: the floor rises 17 mm at 2 m, 24 mm at 2.8 m
  Config fixed;
  fixed.floor.enabled = false;
  const Totals without = run_set({kTenPawns, m, 3, 1}, fixed);
  const Totals with = run_set({kTenPawns, m, 3, 1}, Config{});
  EXPECT_EQ(with.class_correct, with.truths);
  EXPECT_LT(without.class_correct, with.class_correct * 8 / 10);
}

// The robot's pose is off by more than the field margin: the far wall's face enters the field filter. The
// wall search finds the face 70 mm inside and cuts in front of it; without it, the classifier drops the
// strip.
TEST(E2ESynthetic, WallStripsInsideTheFieldAreNotDetections) {
  for (bool walls : {true, false}) {
    Config cfg;
    cfg.field.walls_enabled = walls;
    Pipeline p(cfg);
    std::vector<std::uint16_t> raw(kPixels);
    Totals t;
    for (int k = 0; k < 3; ++k) {
      Scene s = paper_like_scene(kEightPawnsTwoKings, 300u + static_cast<unsigned>(k));
      std::mt19937 rng(1);
      render_depth(s, raw.data(), rng);
      Pose2D reported = s.pose;
      reported.x_mm -= 70.0f;  // the far wall at x = 3000 now appears 30 mm inside the 40 mm margin
      reported.y_mm -= 20.0f;
      const FrameResult& r = p.process(raw.data(), 0, reported);
      std::vector<TrueObject> shifted = s.truth;  // compare in the frame the firmware believes in
      for (auto& o : shifted) {
        o.x_mm -= 70.0f;
        o.y_mm -= 20.0f;
      }
      t.add(score_frame(r.view(), shifted));
      if (walls) {
        ASSERT_TRUE(r.filter.walls[1].found);
        EXPECT_NEAR(r.filter.walls[1].offset_mm, 70.0f,
                    0.5f * 2850.0f * 2850.0f / 344000.0f);  // half a raw step
        EXPECT_GT(r.filter.wall_masked, 100u);
      } else {
        EXPECT_GT(r.classify.rejected, 0u) << "the wall strip was seen and dropped";
      }
    }
    EXPECT_EQ(t.false_positives, 0u);
    EXPECT_EQ(t.matched, t.truths);
  }
}

// Elements against the walls, the pose off by more than the field margin: the wall face is inside the field
// filter and touches them; it must neither become a detection nor swallow them.
TEST(E2ESynthetic, ElementsTouchingAWallStaySeparateFromIt) {
  Pipeline p{Config{}};
  std::vector<std::uint16_t> raw(kPixels);
  for (const Pose2D err :
       {Pose2D{-70.0f, 0.0f, 0.0f}, Pose2D{-50.0f, 40.0f, 0.01f}, Pose2D{0.0f, 0.0f, 0.0f}}) {
    Scene s;
    s.pose = {700.0f, 1050.0f, 0.0f};
    s.noise_sigma_raw = 0.9;
    add_border_walls(s);
    add_element(s, ElementClass::kPawn, 2900, 1050);      // touching the far wall (x = 3000)
    add_element(s, ElementClass::kKing, 2900, 600);       // touching it too
    add_element(s, ElementClass::kTwoPawns, 2650, 1500);  // 250 mm from it
    std::mt19937 rng(11);
    render_depth(s, raw.data(), rng);
    const Pose2D reported{s.pose.x_mm + err.x_mm, s.pose.y_mm + err.y_mm,
                          s.pose.heading_rad + err.heading_rad};
    const FrameResult& r = p.process(raw.data(), 0, reported);
    std::vector<TrueObject> believed = s.truth;  // where the firmware must put them, given the reported pose
    for (auto& o : believed) {
      const float dx = o.x_mm - s.pose.x_mm, dy = o.y_mm - s.pose.y_mm;
      const float c = std::cos(err.heading_rad), sn = std::sin(err.heading_rad);
      o.x_mm = reported.x_mm + c * dx - sn * dy;
      o.y_mm = reported.y_mm + sn * dx + c * dy;
    }
    const FrameScore f = score_frame(r.view(), believed);
    EXPECT_EQ(f.matched, 3u) << "pose error " << err.x_mm << ", " << err.y_mm;
    EXPECT_EQ(f.class_correct, 3u);
    EXPECT_EQ(f.false_positives, 0u);
  }
}

// One cell of the table below: no false detection; ours finds (nearly) all with a small error; far away
// the algebraic fit fails, and with more noise the fixed 2 cm joins split pawns ours keeps.
void check_cell(const std::string& name, double sigma, bool far, Totals& t, double& far_ours) {
  const double recall = 100.0 * t.class_correct / t.truths;
  EXPECT_EQ(t.false_positives, 0u) << name;
  if (name == "ours") {
    EXPECT_GE(recall, sigma < 1.0 ? 100.0 : 95.0) << "sigma " << sigma << (far ? " far" : "");
    EXPECT_LT(t.median_error(), 5.0f);
  }
  if (!far) return;
  if (name == "ours") far_ours = recall;
  if (name == "paper" || name == "ours, algebraic") {
    EXPECT_LT(recall, 90.0) << name << " sigma " << sigma;
  }
  if (sigma > 1.0 && name == "ours, fixed 2 cm") {
    EXPECT_LT(recall, far_ours);
  }
}

// The paper's method against ours, by range, with the mount off: prints the table the docs quote and checks
// it.
TEST(E2ESynthetic, PaperMethodVersusOursByRange) {
  Config paper;  // the paper's choices: fixed 2 cm joins, algebraic fit, 30-35 mm slice
  paper.label.join_tolerance_raw = 0.0;
  paper.classify.fit_method = FitMethod::kAlgebraic;
  paper.classify.slice_min_mm = 30;
  paper.classify.slice_max_mm = 35;
  Config fixed_tol;  // ours with the paper's fixed 2 cm joins
  fixed_tol.label.join_tolerance_raw = 0.0;
  Config algebraic;  // ours with the paper's algebraic fit
  algebraic.classify.fit_method = FitMethod::kAlgebraic;
  const std::pair<float, float> ranges[] = {{700, 1500}, {1500, 2500}, {2500, 3400}};
  std::printf(
      "10 pawns, 3 scenes x 2 frames per cell, mount off by 0.4/0.3 deg and 4 mm: recall (median error)\n");
  double far_ours = 0.0;
  for (double sigma : {0.9, 1.4}) {
    for (auto [name, cfg] :
         {std::pair{"ours", Config{}}, std::pair{"paper", paper}, std::pair{"ours, fixed 2 cm", fixed_tol},
          std::pair{"ours, algebraic", algebraic}}) {
      std::printf("sigma %.1f raw  %-18s", sigma, name);
      for (int k = 0; k < 3; ++k) {
        Totals t = run_set({kTenPawns, mount_off(), 3, 2, ranges[k].first, ranges[k].second, sigma}, cfg);
        std::printf("  %4.0f-%4.0f mm: %5.1f %% (%4.1f mm)", ranges[k].first, ranges[k].second,
                    100.0 * t.class_correct / t.truths, t.median_error());
        check_cell(name, sigma, k == 2, t, far_ours);
      }
      std::printf("\n");
    }
  }
}

// Garbage in: the pipeline stays within its buffers and reports, whatever the frame holds.
TEST(E2ESynthetic, ArbitraryFramesNeverBreakThePipeline) {
  Pipeline p{Config{}};
  std::vector<std::uint16_t> raw(kPixels);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> any(0, 2047), near(500, 900);
  const Pose2D pose{1500, 1050, 0.3f};
  for (int kind = 0; kind < 7; ++kind) {
    for (int i = 0; i < kPixels; ++i) {
      const int u = i % kWidth, v = i / kWidth;
      std::uint16_t value = 0;
      switch (kind) {
        case 0:
          value = 0;
          break;  // all "too near"
        case 1:
          value = kRawNoReading;
          break;  // no reading at all
        case 2:
          value = static_cast<std::uint16_t>(any(rng));
          break;  // uniform garbage
        case 3:
          value = static_cast<std::uint16_t>(near(rng));
          break;  // dense random depths
        case 4:
          value = static_cast<std::uint16_t>(((u / 2 + v / 2) % 2) ? 600 : 950);
          break;  // checkerboard
        case 5:
          value = static_cast<std::uint16_t>((u % 3) ? 700 + v : 2047);
          break;  // stripes
        default:
          value = static_cast<std::uint16_t>(600 + (u * 7 + v * 13) % 400);
          break;  // ramps
      }
      raw[static_cast<std::size_t>(i)] = value;
    }
    for (const std::optional<Pose2D>& po : {std::optional<Pose2D>{}, std::optional<Pose2D>{pose}}) {
      const FrameResult& r = p.process(raw.data(), 0, po);
      EXPECT_LE(r.count, kMaxDetections) << kind;
      EXPECT_LE(r.filter.kept, static_cast<std::uint32_t>(kPixels)) << kind;
      for (const Detection& d : r.view()) {
        EXPECT_TRUE(std::isfinite(d.robot_x_mm) && std::isfinite(d.robot_y_mm)) << kind;
        EXPECT_GE(d.pixels, 200u) << kind;
      }
    }
  }
}

TEST(E2ESynthetic, EnemyRobotIsOneDetectionNextToElements) {
  Scene s;
  s.pose = {150.0f, 1050.0f, 0.0f};
  s.noise_sigma_raw = 0.5;
  add_border_walls(s);
  add_element(s, ElementClass::kPawn, 1000, 900);
  add_element(s, ElementClass::kKing, 1500, 1300);
  add_robot(s, {2000, 800, 0.4f, 300, 350, 330});
  Pipeline p{Config{}};
  std::vector<std::uint16_t> raw(kPixels);
  std::mt19937 rng(2);
  render_depth(s, raw.data(), rng);
  const FrameResult& r = p.process(raw.data(), 0, s.pose);
  const FrameScore f = score_frame(r.view(), s.truth, 200.0f);  // the robot's centre is seen from one side
  EXPECT_EQ(f.matched, 3u);
  EXPECT_EQ(f.class_correct, 3u);
  EXPECT_EQ(f.false_positives, 0u);
}

// A pawn against the face of a box 300 mm wide and 150 mm high, square on or turned, between the box and the
// robot, rendered.
Scene pawn_against_a_box(float range_mm, float yaw_rad, std::vector<std::uint16_t>& raw) {
  Scene s;
  s.pose = {150.0f, 1050.0f, 0.0f};
  s.noise_sigma_raw = 0.5;
  const float bx = 150.0f + range_mm + 200.0f, by = 1050.0f;
  s.boxes.push_back({bx, by, 75.0f, 150.0f, 0.0f, 150.0f, yaw_rad});
  // the face towards the robot, on the line to the box's centre: 75 / cos(yaw) in front of it
  add_element(s, ElementClass::kPawn, bx - 75.0f / std::cos(yaw_rad) - 102.0f, by);
  raw.resize(kPixels);
  std::mt19937 rng(5);
  render_depth(s, raw.data(), rng);
  return s;
}

// A pawn standing against a box's face at 1.2 and 2 m, the box square on or turned 20 degrees: joined to the
// box above its socket slice, it is found as a part of the slice, and not without that split. Nothing else
// is an element there (the box, 150 mm high, is an obstacle).
TEST(E2ESynthetic, APawnTouchingABoxIsFoundAsAPartOfItsSlice) {
  for (const float range : {1200.0f, 2000.0f}) {
    for (const float yaw : {0.0f, 0.35f}) {
      std::vector<std::uint16_t> raw;
      const Scene s = pawn_against_a_box(range, yaw, raw);
      const std::string at = "range " + std::to_string(range) + " yaw " + std::to_string(yaw);
      Config off;
      off.classify.touching = false;
      Pipeline without{off};
      EXPECT_EQ(score_frame(without.process(raw.data(), 0, s.pose).view(), s.truth, 60.0f).class_correct, 0u)
          << at << ": without the split it is lost";
      Pipeline p{Config{}};
      const FrameResult& r = p.process(raw.data(), 0, s.pose);
      const FrameScore f = score_frame(r.view(), s.truth, 60.0f);
      EXPECT_EQ(f.class_correct, 1u) << at;
      const auto elements = std::count_if(r.view().begin(), r.view().end(),
                                          [](const Detection& d) { return d.cls != ElementClass::kRobot; });
      EXPECT_EQ(elements, 1) << at;
      if (::testing::Test::HasFailure())
        for (const ClusterVerdict& v : p.classifier().verdicts()) print_verdict(v);
    }
  }
}

// Every king figure shape, alone and on one or two pawns, at near, middle and far range, turned, with the
// measured sensor model: the right class, within 20 mm (the socket decides, whatever stands on it).
TEST(E2ESynthetic, EveryKingFigureIsItsClassAtEveryRange) {
  Pipeline p{Config{}};
  std::vector<std::uint16_t> raw(kPixels);
  std::mt19937 rng(11);
  int checked = 0;
  for (int f = 0; f < kFigureCount; ++f) {
    for (const ElementClass c :
         {ElementClass::kKing, ElementClass::kKingOnPawn, ElementClass::kKingOnTwoPawns}) {
      for (const float range : {900.0f, 1800.0f, 2700.0f}) {
        Scene s;
        s.pose = {150.0f, 1050.0f, 0.0f};
        s.effects = kinect_v1_effects();
        s.noise_sigma_raw = kKinectV1SigmaRaw;
        add_border_walls(s);
        add_element(s, c, 150.0f + range, 1050.0f - 0.2f * range, static_cast<Figure>(f),
                    0.7f * static_cast<float>(f));
        render_depth(s, raw.data(), rng);
        const FrameResult& r = p.process(raw.data(), 0, s.pose);
        const FrameScore fs = score_frame(r.view(), s.truth, 20.0f);
        EXPECT_EQ(r.count, 1u) << "figure " << f << " " << class_name(c) << " at " << range << " mm";
        EXPECT_EQ(fs.class_correct, 1u) << "figure " << f << " " << class_name(c) << " at " << range << " mm";
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, kFigureCount * 9);
}

// A robot of the k-th shape and the given size (mm) at the given range, and a pawn nearer, with the
// measured sensor model.
Scene robot_and_pawn(int k, float size, float range) {
  const auto shape = static_cast<RobotShape>(k);
  Scene s;
  s.pose = {150.0f, 1050.0f, 0.0f};
  s.effects = kinect_v1_effects();
  s.noise_sigma_raw = kKinectV1SigmaRaw;
  add_border_walls(s);
  const float sx = shape == RobotShape::kCylinder ? std::max(size, 300.0f) : size;
  add_robot(s, {150.0f + range, 1200.0f, 0.3f * static_cast<float>(k), sx, size, 300.0f, shape});
  add_element(s, ElementClass::kPawn, 150.0f + 0.6f * range, 850.0f);
  return s;
}

// Every enemy robot shape, the smallest and largest sizes, near and far, next to a pawn: one robot detection
// within 300 mm of its centre (it is seen from one side), the pawn still found.
TEST(E2ESynthetic, EveryRobotShapeIsOneRobotDetection) {
  Pipeline p{Config{}};
  std::vector<std::uint16_t> raw(kPixels);
  std::mt19937 rng(12);
  for (int k = 0; k < kRobotShapeCount; ++k) {
    for (const float size : {220.0f, 350.0f}) {
      for (const float range : {1200.0f, 2600.0f}) {
        const Scene s = robot_and_pawn(k, size, range);
        render_depth(s, raw.data(), rng);
        const FrameResult& r = p.process(raw.data(), 0, s.pose);
        const FrameScore fs = score_frame(r.view(), s.truth, 300.0f);
        const std::string what =
            "shape " + std::to_string(k) + " size " + std::to_string(size) + " at " + std::to_string(range);
        EXPECT_EQ(r.count, 2u) << what;
        EXPECT_EQ(fs.class_correct, 2u) << what;
        if (fs.class_correct != 2u)
          for (const ClusterVerdict& v : p.classifier().verdicts()) print_verdict(v);
      }
    }
  }
}

// A robot's centres in the top view, for the tracker (docs/tracking.md): the centroid of what the sensor sees
// lies on the near side of its middle, the median and the inter-quartile mean near it, and the middle of its
// top (the beacon mast) within 40 mm of the true centre when the mast is part of the detection, for every
// shape at 1.2 and 2.6 m.
TEST(E2ESynthetic, ARobotsCentresLieWhereItsVisibleSideSaysTheyShould) {
  Config cfg;
  cfg.track.centre = TrackCentre::kTop;  // (the point centres are computed for a tracker that uses one)
  Pipeline p{cfg};
  std::vector<std::uint16_t> raw(kPixels);
  std::mt19937 rng(13);
  int with_mast = 0;
  for (int k = 0; k < kRobotShapeCount; ++k) {
    for (const float range : {1200.0f, 2600.0f}) {
      const Scene s = robot_and_pawn(k, 300.0f, range);
      render_depth(s, raw.data(), rng);
      const FrameResult& r = p.process(raw.data(), 0, s.pose);
      const std::string what = "shape " + std::to_string(k) + " at " + std::to_string(range);
      const auto robot = std::find_if(r.view().begin(), r.view().end(),
                                      [](const Detection& d) { return d.cls == ElementClass::kRobot; });
      ASSERT_NE(robot, r.view().end()) << what;
      // the true centre in the robot frame (heading 0)
      const float tx = s.truth[0].x_mm - s.pose.x_mm, ty = s.truth[0].y_mm - s.pose.y_mm;
      EXPECT_LT(robot->robot_x_mm, tx - 20.0f) << what;  // the visible side is nearer
      // the mast belongs to the cluster when the detection is as high as it (a square box seen close up
      // hides its top face, and the mast 150 mm behind its front is a cluster of its own)
      if (robot->height_mm > 340.0f) {
        ++with_mast;
        EXPECT_LT(std::hypot(robot->top_x_mm - tx, robot->top_y_mm - ty), 40.0f) << what;
      }
      EXPECT_LT(std::hypot(robot->median_x_mm - robot->robot_x_mm, robot->median_y_mm - robot->robot_y_mm),
                150.0f)
          << what;
      EXPECT_LT(std::hypot(robot->trimmed_x_mm - robot->robot_x_mm, robot->trimmed_y_mm - robot->robot_y_mm),
                150.0f)
          << what;
    }
  }
  EXPECT_GE(with_mast, 7);  // (measured: all but the square box at 1.2 m)
}

}  // namespace
}  // namespace kp
