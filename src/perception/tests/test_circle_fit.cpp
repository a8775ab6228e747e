// Unit tests of the circle fits: exact circles, noisy front arcs (the paper's fit underestimates),
// degeneracy.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "kp/circle_fit.hpp"

namespace kp {
namespace {

// A circle (mm) and the arc of it to sample (degrees).
struct Arc {
  double cx, cy, r, from_deg, to_deg;
};

// n points on the arc, their radius off by Gaussian noise of sd sigma (mm; 0: exact).
std::vector<Point2f> arc(const Arc& c, int n, double sigma, std::mt19937& rng) {
  const auto [cx, cy, r, from_deg, to_deg] = c;
  std::normal_distribution<double> noise(0.0, sigma > 0 ? sigma : 1.0);
  std::vector<Point2f> pts;
  pts.reserve(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    const double a = (from_deg + (to_deg - from_deg) * k / (n - 1)) * std::numbers::pi / 180.0;
    const double rr = r + (sigma > 0 ? noise(rng) : 0.0);
    pts.push_back({static_cast<float>(cx + rr * std::cos(a)), static_cast<float>(cy + rr * std::sin(a))});
  }
  return pts;
}

TEST(CircleFit, ExactPointsGiveTheExactCircle) {
  std::mt19937 rng(1);
  const auto pts = arc({1000, 200, 100, 0, 360}, 60, 0, rng);
  const CircleFit a = fit_circle_algebraic(pts);
  ASSERT_TRUE(a.ok);
  EXPECT_NEAR(a.cx, 1000, 1e-2);
  EXPECT_NEAR(a.cy, 200, 1e-2);
  EXPECT_NEAR(a.r, 100, 1e-2);
  EXPECT_LT(a.rms, 1e-2);
  const CircleFit g = fit_circle_geometric(pts, {true, 990, 190, 90, 0});
  ASSERT_TRUE(g.ok);
  EXPECT_NEAR(g.r, 100, 1e-3);
  const CircleFit k = fit_circle_known_radius(pts, 100, 950, 210);
  EXPECT_NEAR(k.cx, 1000, 1e-3);
  EXPECT_NEAR(k.cy, 200, 1e-3);
}

TEST(CircleFit, ExactFrontArcIsStillExact) {
  std::mt19937 rng(1);
  // the sensor at the origin sees the side of a pawn at (1500, 0) facing it: angles 120..240 degrees
  const auto pts = arc({1500, 0, 100, 120, 240}, 40, 0, rng);
  const CircleFit a = fit_circle_algebraic(pts);
  ASSERT_TRUE(a.ok);
  EXPECT_NEAR(a.cx, 1500, 0.05);
  EXPECT_NEAR(a.r, 100, 0.05);
}

// The paper's algebraic fit is biased low on a noisy partial arc; the geometric fits are not.
TEST(CircleFit, NoisyFrontArcAlgebraicUnderestimatesGeometricDoesNot) {
  std::mt19937 rng(7);
  double alg_r = 0, geo_r = 0, alg_c = 0, known_c = 0;
  const int trials = 200;
  for (int t = 0; t < trials; ++t) {
    const auto pts = arc({2000, 0, 100, 130, 230}, 80, 6.0, rng);  // 100 degrees of arc, 6 mm noise (~2 m)
    const CircleFit a = fit_circle_algebraic(pts);
    const CircleFit g = fit_circle_geometric(pts, a);
    const CircleFit k = fit_circle_known_radius(pts, 100, a.cx, a.cy);
    ASSERT_TRUE(a.ok);
    alg_r += a.r;
    geo_r += g.r;
    alg_c += std::hypot(a.cx - 2000, a.cy);
    known_c += std::hypot(k.cx - 2000, k.cy);
  }
  alg_r /= trials;
  geo_r /= trials;
  alg_c /= trials;
  known_c /= trials;
  // measured (seed 7): algebraic ~ 88 mm, geometric ~ 99 mm; centre error ~ 13 mm vs ~ 2 mm
  EXPECT_LT(alg_r, 95.0);
  EXPECT_NEAR(geo_r, 100.0, 4.0);
  EXPECT_LT(known_c, alg_c / 2.0);
  EXPECT_LT(known_c, 4.0);
}

TEST(CircleFit, DegenerateInputsAreRejected) {
  std::vector<Point2f> two{{0, 0}, {1, 1}};
  EXPECT_FALSE(fit_circle_algebraic(two).ok);
  std::vector<Point2f> line;
  line.reserve(20);
  for (int k = 0; k < 20; ++k) line.push_back({static_cast<float>(k), 0.0f});
  EXPECT_FALSE(fit_circle_algebraic(line).ok);
  EXPECT_FALSE(fit_circle_geometric(two, CircleFit{}).ok);
}

}  // namespace
// A box's corner seen from the front (two faces at right angles, 140 mm each, 1500 mm ahead) lies on two
// straight lines; a pawn's front half does not: its residual to two faces is a good part of its 100 mm
// radius, far above its circle's.
TEST(TwoFaces, ABoxCornerIsTwoLinesAPawnsFrontIsNot) {
  std::vector<Point2f> corner, arc;
  for (int k = 0; k <= 100; ++k) {
    const float t = 140.0f * static_cast<float>(k) / 100.0f;
    corner.push_back({1400.0f + t * 0.7071f, t * 0.7071f});   // the left face
    corner.push_back({1400.0f + t * 0.7071f, -t * 0.7071f});  // the right face
    const double a = std::numbers::pi * (0.5 + static_cast<double>(k) / 100.0);
    arc.push_back(
        {1500.0f + 100.0f * static_cast<float>(std::cos(a)), 100.0f * static_cast<float>(std::sin(a))});
  }
  EXPECT_LT(two_faces_rms(corner, 1.0, 0.0), 0.01);
  const double arc_faces = two_faces_rms(arc, 1.0, 0.0);
  EXPECT_GT(arc_faces, 5.0);
  EXPECT_LT(circle_rms(arc, 1500.0, 0.0, 100.0), 0.01);
  // too few points for two faces of six: no answer (0)
  EXPECT_EQ(two_faces_rms(std::span<const Point2f>(arc.data(), 11), 1.0, 0.0), 0.0);
}

}  // namespace kp
