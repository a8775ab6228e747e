// End-to-end: rendered dumps with known elements, noise and mount error, through the whole pipeline.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "kp/pipeline.hpp"
#include "kp/scene_render.hpp"
#include "kp/scoring.hpp"

namespace kp {
namespace {

constexpr float kDeg = static_cast<float>(std::numbers::pi / 180.0);

// Places elements in front of a robot at (150, 1050) looking along +x, 0.7-2.8 m away, inside the field and
// not hidden behind one another.
Scene paper_like_scene(const std::vector<ElementClass>& classes, unsigned seed) {
  Scene s;
  s.pose = {150.0f, 1050.0f, 0.0f};
  s.noise_sigma_raw = 0.5;
  add_border_walls(s);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> range(700.0f, 2800.0f), bearing(-24.0f * kDeg, 24.0f * kDeg);
  struct Placed {
    float r, b, half, h;
  };
  std::vector<Placed> placed;
  for (ElementClass c : classes) {
    for (int attempt = 0; attempt < 1000; ++attempt) {
      const float r = range(rng), b = bearing(rng);
      const float x = s.pose.x_mm + r * std::cos(b), y = s.pose.y_mm + r * std::sin(b);
      if (x < 250 || x > 2850 || y < 250 || y > 1850) continue;
      const float half = std::atan(130.0f / r);
      const float h = c == ElementClass::kPawn ? 50.0f : (c == ElementClass::kTwoPawns ? 100.0f : 300.0f);
      bool ok = true;
      for (const Placed& p : placed) {
        const float dx = x - (s.pose.x_mm + p.r * std::cos(p.b)), dy = y - (s.pose.y_mm + p.r * std::sin(p.b));
        if (std::hypot(dx, dy) < 300.0f) ok = false;
        if (std::fabs(b - p.b) < half + p.half) {  // same line of sight: the nearer one must be low and far enough
          const Placed& nearer = p.r < r ? p : Placed{r, b, half, h};
          const float ratio = std::max(r, p.r) / std::min(r, p.r);
          if (nearer.h > 100.0f || ratio < 1.6f) ok = false;
        }
      }
      if (!ok) continue;
      add_element(s, c, x, y);
      placed.push_back({r, b, half, h});
      break;
    }
  }
  return s;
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

Totals run_set(const std::vector<ElementClass>& classes, const Config& cfg, const MountConfig& true_mount,
               int scenes, int frames) {
  Totals t;
  Pipeline p(cfg);
  std::vector<std::uint16_t> raw(kPixels);
  for (int k = 0; k < scenes; ++k) {
    Scene s = paper_like_scene(classes, 100u + static_cast<unsigned>(k));
    s.mount = true_mount;
    std::mt19937 rng(7u + static_cast<unsigned>(k));
    for (int f = 0; f < frames; ++f) {
      render_depth(s, raw.data(), rng);
      const FrameResult& r = p.process(raw.data(), 0, s.pose);
      t.add(score_frame(r.view(), s.truth));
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
const std::vector<ElementClass> kKingsAndStacks = {ElementClass::kKing, ElementClass::kKing, ElementClass::kKingOnPawn,
                                                   ElementClass::kKingOnTwoPawns, ElementClass::kTwoPawns};

TEST(E2ESynthetic, PaperTestsAllFoundWithExactMount) {
  for (const auto* set : {&kTenPawns, &kEightPawnsTwoKings, &kKingsAndStacks}) {
    Totals t = run_set(*set, Config{}, MountConfig{}, 3, 2);
    EXPECT_EQ(t.matched, t.truths);
    EXPECT_EQ(t.class_correct, t.truths);
    EXPECT_EQ(t.false_positives, 0u);
    EXPECT_LT(t.median_error(), 10.0f);
  }
}

TEST(E2ESynthetic, PaperTestsAllFoundWithTheMountOffByTenthsOfADegree) {
  for (const auto* set : {&kTenPawns, &kEightPawnsTwoKings, &kKingsAndStacks}) {
    Totals t = run_set(*set, Config{}, mount_off(), 3, 2);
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
  const Totals without = run_set(kTenPawns, fixed, m, 3, 1);
  const Totals with = run_set(kTenPawns, Config{}, m, 3, 1);
  EXPECT_EQ(with.class_correct, with.truths);
  EXPECT_LT(without.class_correct, with.class_correct * 8 / 10);
}

// The robot's pose is off by more than the field margin: the far wall's face enters the field filter.
TEST(E2ESynthetic, WallStripsInsideTheFieldAreNotDetections) {
  Config cfg;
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
    // compare in the frame the firmware believes in
    std::vector<TrueObject> shifted = s.truth;
    for (auto& o : shifted) {
      o.x_mm -= 70.0f;
      o.y_mm -= 20.0f;
    }
    t.add(score_frame(r.view(), shifted));
    EXPECT_GT(r.classify.rejected, 0u) << "the wall strip was seen and rejected";
  }
  EXPECT_EQ(t.false_positives, 0u);
  EXPECT_EQ(t.matched, t.truths);
}

TEST(E2ESynthetic, EnemyRobotIsOneDetectionNextToElements) {
  Scene s;
  s.pose = {150.0f, 1050.0f, 0.0f};
  s.noise_sigma_raw = 0.5;
  add_border_walls(s);
  add_element(s, ElementClass::kPawn, 1000, 900);
  add_element(s, ElementClass::kKing, 1500, 1300);
  add_robot(s, 2000, 800, 0.4f, 300, 350, 330);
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

}  // namespace
}  // namespace kp
