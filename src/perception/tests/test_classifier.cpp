// Unit tests of stage 5: each class boundary, a pawn's socket fit, the enemy robot, a wall strip.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "kp/classifier.hpp"

namespace kp {
namespace {

TEST(Classifier, HeightBoundaries) {
  const ClassifyConfig c;
  EXPECT_FALSE(class_by_height(c, 29.9f).has_value());
  EXPECT_EQ(class_by_height(c, 30.0f), ElementClass::kPawn);
  EXPECT_EQ(class_by_height(c, 64.9f), ElementClass::kPawn);
  EXPECT_FALSE(class_by_height(c, 65.0f).has_value());  // a wall's top (70 mm) is neither
  EXPECT_FALSE(class_by_height(c, 87.9f).has_value());  // nor a 75 mm box measured high
  EXPECT_EQ(class_by_height(c, 88.0f), ElementClass::kTwoPawns);
  EXPECT_EQ(class_by_height(c, 174.9f), ElementClass::kTwoPawns);
  EXPECT_EQ(class_by_height(c, 175.0f), ElementClass::kKing);
  EXPECT_EQ(class_by_height(c, 274.9f), ElementClass::kKing);
  EXPECT_EQ(class_by_height(c, 275.0f), ElementClass::kKingOnPawn);
  EXPECT_EQ(class_by_height(c, 324.9f), ElementClass::kKingOnPawn);
  EXPECT_EQ(class_by_height(c, 325.0f), ElementClass::kKingOnTwoPawns);
  EXPECT_EQ(class_by_height(c, 350.0f), ElementClass::kKingOnTwoPawns);
}

struct ClusterImage {
  std::vector<std::uint8_t> mask = std::vector<std::uint8_t>(kPixels, 0);
  VertexImage vtx;
  void set(int u, int v, float x, float y, float h) {
    const auto i = static_cast<std::size_t>(v * kWidth + u);
    mask[i] = 1;
    vtx.set(static_cast<int>(i), {x, y, h, x});
  }
  // A cylinder (mm) drawn from pixel (u0, v0) over cols columns.
  struct Cylinder {
    float cx, cy, r, top, bottom = 0.0f;
  };
  // The visible front half of a cylinder at (cx, cy) seen from the origin: columns = angle (the first one
  // on the left, +y), rows = height; columns [hide_from, hide_to) are left out (hidden).
  void cylinder(int u0, int v0, const Cylinder& c, int cols, int hide_from = 0, int hide_to = 0) {
    const auto [cx, cy, r, top, bottom] = c;
    const int rows = static_cast<int>((top - bottom) / 2.0f);
    for (int k = 0; k < cols; ++k) {
      if (k >= hide_from && k < hide_to) continue;
      // the half facing the origin: from 90 to 270 degrees around the direction away from the sensor
      const double a = std::atan2(cy, cx) + std::numbers::pi * (0.5 + static_cast<double>(k) / (cols - 1));
      for (int j = 0; j < rows; ++j)
        set(u0 + k, v0 + j, cx + r * static_cast<float>(std::cos(a)),
            cy + r * static_cast<float>(std::sin(a)), top - 2.0f * static_cast<float>(j));
    }
  }
};

// The image labelled and classified by c (whose verdicts then tell why).
std::vector<Detection> classify_with(Classifier& c, const ClusterImage& im, ClassifyStats& st,
                                     const std::optional<Pose2D>& pose = std::nullopt) {
  Labeler l(LabelConfig{}, 34400.0);
  l.label(im.mask.data(), im.vtx);
  std::vector<Detection> out(kMaxDetections);
  out.resize(c.classify(l.runs(), l.clusters(), im.vtx, pose, out, st));
  return out;
}

std::vector<Detection> run(const ClusterImage& im, const ClassifyConfig& cc, ClassifyStats& st,
                           const std::optional<Pose2D>& pose = std::nullopt) {
  Classifier c(cc, 34400.0, 4096);
  return classify_with(c, im, st, pose);
}

TEST(Classifier, PawnSocketFitGivesTheCentreBehindTheVisibleArc) {
  ClusterImage im;
  im.cylinder(100, 100, {1200, 300, 100, 50}, 60);
  ClassifyStats st;
  const auto d = run(im, ClassifyConfig{}, st, Pose2D{500, 400, static_cast<float>(std::numbers::pi / 2)});
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].cls, ElementClass::kPawn);
  EXPECT_NEAR(d[0].robot_x_mm, 1200, 1.0);
  EXPECT_NEAR(d[0].robot_y_mm, 300, 1.0);
  EXPECT_NEAR(d[0].radius_mm, 100, 1.0);
  EXPECT_NEAR(d[0].height_mm, 50, 1e-3);
  // field frame: robot at (500, 400) facing +y: robot x -> field +y, robot y -> field -x
  ASSERT_TRUE(d[0].has_field);
  EXPECT_NEAR(d[0].field_x_mm, 500 - 300, 1.0);
  EXPECT_NEAR(d[0].field_y_mm, 400 + 1200, 1.0);
}

TEST(Classifier, KingOnTwoPawnsAndTheSmallClusterRule) {
  ClusterImage im;
  im.cylinder(118, 50, {1500, 0, 40, 348, 150}, 24);  // the figure: 24 x 99 px
  im.cylinder(100, 149, {1500, 0, 100, 150}, 60);     // two pawns and the king's base: 60 x 75 px
  for (int u = 0; u < 10; ++u)                        // a 10 x 15 = 150 px blob: below the paper's 200
    for (int v = 0; v < 15; ++v) im.set(300 + u, 50 + v, 1500, 600 - 3.0f * u, 60 - 3.0f * v);
  ClassifyStats st;
  const auto d = run(im, ClassifyConfig{}, st);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].cls, ElementClass::kKingOnTwoPawns);
  EXPECT_EQ(st.too_small, 1u);
}

// A cylinder of a pawn's radius but full width up to 348 mm passes the socket test and is as tall as a king
// on two pawns, but no king's figure is that wide: it is a robot (a round one, or a flat front that fits a
// circle).
TEST(Classifier, AFullWidthTallCylinderIsTheRobotNotAKing) {
  ClusterImage im;
  im.cylinder(100, 50, {1500, 0, 100, 348}, 60);  // 60 x 174 px
  ClassifyStats st;
  const auto d = run(im, ClassifyConfig{}, st);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].cls, ElementClass::kRobot);
  ClassifyConfig wide;
  wide.king_max_upper_width_mm = 250.0;  // allow wide figures: the same cluster is a king on two pawns
  const auto k = run(im, wide, st);
  ASSERT_EQ(k.size(), 1u);
  EXPECT_EQ(k[0].cls, ElementClass::kKingOnTwoPawns);
}

TEST(Classifier, ABoxIsTheEnemyRobotAndALowWallStripIsDropped) {
  ClusterImage im;
  // robot: a flat 400 mm face, 300 mm high, 1500 mm ahead
  for (int u = 0; u < 80; ++u)
    for (int v = 0; v < 100; ++v) im.set(200 + u, 100 + v, 1500, 200 - 5.0f * u, 300 - 3.0f * v);
  // wall strip: 1200 mm long, 60 mm high, 2500 mm ahead
  for (int u = 0; u < 240; ++u)
    for (int v = 0; v < 5; ++v) im.set(300 + u, 300 + v, 2500, 600 - 5.0f * u, 60 - 10.0f * v);
  ClassifyStats st;
  const auto d = run(im, ClassifyConfig{}, st);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].cls, ElementClass::kRobot);
  EXPECT_NEAR(d[0].robot_x_mm, 1500, 1e-3);
  EXPECT_NEAR(d[0].nearest_x_mm, 1500, 1e-3);
  EXPECT_EQ(st.rejected, 1u);
}

// A king whose base is hidden fails the socket fit; its narrow figure must not become the enemy robot.
TEST(Classifier, ATallNarrowClusterIsNotTheRobot) {
  ClusterImage im;
  im.cylinder(100, 50, {1500, 0, 45, 300},
              40);  // a 90 mm wide figure, 300 mm high, no socket slice at 20-45 mm
  for (int v = 0; v < kHeight; ++v)
    for (int u = 0; u < kWidth; ++u)
      if (im.mask[static_cast<std::size_t>(v * kWidth + u)] && im.vtx.at(v * kWidth + u).h_mm < 150)
        im.mask[static_cast<std::size_t>(v * kWidth + u)] = 0;  // only the part above 150 mm is in view
  ClassifyStats st;
  const auto d = run(im, ClassifyConfig{}, st);
  EXPECT_EQ(d.size(), 0u);
  EXPECT_EQ(st.rejected, 1u);
}

TEST(Classifier, PaperModeUsesTheAlgebraicRadius) {
  ClusterImage im;
  im.cylinder(100, 100, {1200, 300, 100, 50}, 60);
  ClassifyConfig cc;
  cc.fit_method = FitMethod::kAlgebraic;
  cc.slice_min_mm = 30;
  cc.slice_max_mm = 35;
  ClassifyStats st;
  const auto d = run(im, cc, st);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].cls, ElementClass::kPawn);
  EXPECT_NEAR(d[0].radius_mm, 100, 0.5);
}

// A nearer flat face (mm ahead) over columns [u0, u1) and rows [v0, v1), up to 200 mm high.
void occluder(ClusterImage& im, int u0, int u1, int v0, int v1, float x_mm) {
  for (int u = u0; u < u1; ++u)
    for (int v = v0; v < v1; ++v)
      im.set(u, v, x_mm, 150.0f - 3.0f * static_cast<float>(u - u0),
             200.0f - 1.0f * static_cast<float>(v - v0));
}

std::vector<Detection> of_class(const std::vector<Detection>& d, ElementClass c) {
  std::vector<Detection> out;
  for (const Detection& x : d)
    if (x.cls == c) out.push_back(x);
  return out;
}

// A pawn whose left 40 % a nearer object hides: its silhouette is too narrow for the width test, but its
// visible edge lies one radius from the centre the arc gives, so it is a pawn at its place; without the
// occlusion test it is lost.
TEST(Classifier, APawnCutByANearerObjectIsTestedOnItsVisibleSide) {
  ClusterImage im;
  im.cylinder(100, 100, {1500, 0, 100, 50}, 60, 0, 24);  // columns 100..123 hidden
  occluder(im, 80, 124, 20, 126, 900.0f);                // ends where the pawn's visible part begins
  ClassifyStats st;
  Classifier c(ClassifyConfig{}, 34400.0, 4096);
  const std::vector<Detection> out = classify_with(c, im, st);
  const auto pawns = of_class(out, ElementClass::kPawn);
  ASSERT_EQ(pawns.size(), 1u);
  EXPECT_NEAR(pawns[0].robot_x_mm, 1500, 2.0);
  EXPECT_NEAR(pawns[0].robot_y_mm, 0, 2.0);
  bool seen = false;
  for (const ClusterVerdict& v : c.verdicts()) {
    if (v.verdict != Verdict::kElement) continue;
    EXPECT_EQ(v.cut, Cut::kLeft);
    seen = true;
  }
  EXPECT_TRUE(seen);
  ClassifyConfig off;
  off.occlusion = false;
  EXPECT_TRUE(of_class(run(im, off, st), ElementClass::kPawn).empty());
}

// The same pawn with the occluder 30 px away across the floor: nothing hides it there, so its narrow
// silhouette fails the width test.
TEST(Classifier, ANearerObjectAcrossTheFloorCutsNothing) {
  ClusterImage im;
  im.cylinder(100, 100, {1500, 0, 100, 50}, 60, 0, 24);
  occluder(im, 60, 94, 20, 126, 900.0f);
  ClassifyStats st;
  EXPECT_TRUE(of_class(run(im, ClassifyConfig{}, st), ElementClass::kPawn).empty());
}

// A pawn of which only the left third shows: a figure could stand on its hidden centre, so no class is
// given, and it is not the robot either.
TEST(Classifier, AnElementWhoseCentreIsHiddenIsNotReported) {
  ClusterImage im;
  im.cylinder(100, 60, {1500, 0, 100, 100}, 60, 20, 60);  // two pawns' height; columns 120..159 hidden
  occluder(im, 120, 170, 0, 120, 900.0f);
  ClassifyStats st;
  for (const Detection& d : run(im, ClassifyConfig{}, st)) {
    EXPECT_GT(std::hypot(d.robot_x_mm - 1500, d.robot_y_mm), 150.0f) << class_name(d.cls);
  }
}

// Two pawns with a narrow nearer post in front of their middle: two clusters, each cut, each fitting the
// same circle: one element.
TEST(Classifier, AnElementSplitByANearerPostIsOneElement) {
  ClusterImage im;
  im.cylinder(100, 60, {1500, 0, 100, 100}, 60, 29, 31);
  occluder(im, 129, 131, 0, 120, 900.0f);
  ClassifyStats st;
  Classifier c(ClassifyConfig{}, 34400.0, 4096);
  const std::vector<Detection> out = classify_with(c, im, st);
  int parts = 0;
  for (const ClusterVerdict& v : c.verdicts()) parts += v.verdict == Verdict::kElement ? 1 : 0;
  EXPECT_EQ(parts, 2);  // each half passes on its own
  const auto two = of_class(out, ElementClass::kTwoPawns);
  ASSERT_EQ(two.size(), 1u);
  EXPECT_NEAR(two[0].robot_x_mm, 1500, 3.0);
  EXPECT_NEAR(two[0].robot_y_mm, 0, 3.0);
}

// A round robot as tall as a king on two pawns, its left part hidden: its body reaches the visible edge of
// its base, so it is no king.
TEST(Classifier, ACutTallCylinderWhoseBodyReachesItsEdgeIsNoKing) {
  ClusterImage im;
  im.cylinder(100, 50, {1500, 0, 100, 348}, 60, 0, 20);
  occluder(im, 80, 120, 0, 240, 900.0f);
  ClassifyStats st;
  for (const Detection& d : run(im, ClassifyConfig{}, st)) {
    EXPECT_TRUE(d.cls == ElementClass::kRobot || std::hypot(d.robot_x_mm - 1500, d.robot_y_mm) > 150.0f)
        << class_name(d.cls);
  }
}

}  // namespace
}  // namespace kp
