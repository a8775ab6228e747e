// Unit tests of stage 4: runs split by the 3D test, joins across rows, label collisions, stacked parts.
#include <gtest/gtest.h>

#include <vector>

#include "kp/labeling.hpp"

namespace kp {
namespace {

struct Image {
  std::vector<std::uint8_t> mask = std::vector<std::uint8_t>(kPixels, 0);
  VertexImage vtx;
  void set(int u, int v, float x, float y, float h, float d = 1000.0f) {
    const auto i = static_cast<std::size_t>(v * kWidth + u);
    mask[i] = 1;
    vtx.set(static_cast<int>(i), {x, y, h, d});
  }
};

constexpr double kScale = 34400.0;

TEST(Labeling, ARunIsSplitByThe20mmTest) {
  Image im;
  // ten pixels in row 10, 5 mm apart in y, with a jump of 25 mm between columns 104 and 105
  for (int k = 0; k < 10; ++k) im.set(100 + k, 10, 1000.0f, -5.0f * k - (k >= 5 ? 25.0f : 0.0f), 30.0f);
  Labeler l(LabelConfig{}, kScale);
  l.label(im.mask.data(), im.vtx);
  ASSERT_EQ(l.runs().size(), 2u);
  EXPECT_EQ(l.runs()[0].begin, 100);
  EXPECT_EQ(l.runs()[0].end, 105);
  EXPECT_EQ(l.runs()[1].begin, 105);
  EXPECT_EQ(l.clusters().size(), 2u);
  EXPECT_EQ(l.clusters()[0].pixels, 5u);
}

TEST(Labeling, A19mmStepDoesNotSplit) {
  Image im;
  for (int k = 0; k < 10; ++k) im.set(100 + k, 10, 1000.0f, -5.0f * k - (k >= 5 ? 14.0f : 0.0f), 30.0f);
  Labeler l(LabelConfig{}, kScale);
  l.label(im.mask.data(), im.vtx);
  EXPECT_EQ(l.runs().size(), 1u);
  EXPECT_EQ(l.clusters().size(), 1u);
}

TEST(Labeling, RowsJoinOnlyWhenTheirVerticesAreClose) {
  Image im;
  for (int u = 50; u < 60; ++u) {
    im.set(u, 20, 1000, -float(u), 40);
    im.set(u, 21, 1000, -float(u), 35);  // 5 mm lower: joins
    im.set(u, 22, 1060, -float(u), 35);  // 60 mm farther: a different object
  }
  Labeler l(LabelConfig{}, kScale);
  l.label(im.mask.data(), im.vtx);
  ASSERT_EQ(l.clusters().size(), 2u);
  EXPECT_EQ(l.cluster_at(55, 20), l.cluster_at(55, 21));
  EXPECT_NE(l.cluster_at(55, 21), l.cluster_at(55, 22));
  EXPECT_EQ(l.cluster_at(10, 10), -1);
}

TEST(Labeling, LabelCollisionsResolveToOneObject) {
  // A "U": two arms that only meet in the bottom row; then a "W" with three arms.
  Image im;
  for (int v = 0; v < 5; ++v) {
    im.set(10, v, 1000, 0, 40);
    im.set(20, v, 1000, -10, 40);
    im.set(30, v, 1000, -20, 40);
  }
  for (int u = 10; u <= 30; ++u) im.set(u, 5, 1000, -float(u - 10), 40);
  Labeler l(LabelConfig{}, kScale);
  l.label(im.mask.data(), im.vtx);
  ASSERT_EQ(l.clusters().size(), 1u);
  EXPECT_EQ(l.clusters()[0].pixels, 15u + 21u);
  EXPECT_EQ(l.cluster_at(10, 0), l.cluster_at(30, 0));
}

TEST(Labeling, ToleranceGrowsWithRange) {
  // 30 mm apart at 3 m: one raw step there is 26 mm, so 1.5 steps = 39 mm join; at 1 m they do not.
  Image im;
  for (int k = 0; k < 4; ++k) im.set(10 + k, 5, 3000, -30.0f * k, 30, 3000);
  for (int k = 0; k < 4; ++k) im.set(10 + k, 50, 1000, -30.0f * k, 30, 1000);
  Labeler l(LabelConfig{}, kScale);
  l.label(im.mask.data(), im.vtx);
  EXPECT_EQ(l.clusters().size(), 1u + 4u);
  LabelConfig paper;
  paper.join_tolerance_raw = 0.0;  // the paper's fixed 2 cm
  Labeler lp(paper, kScale);
  lp.label(im.mask.data(), im.vtx);
  EXPECT_EQ(lp.clusters().size(), 8u);
}

TEST(Labeling, StackedPartsWithOverlappingFootprintsAreJoined) {
  Image im;
  // lower part: a 20 x 10 block at heights 10..50 around (1000, 0); upper part 60..250 above its centre,
  // separated in the image by an empty row (as when the figure's base is hidden).
  for (int v = 0; v < 10; ++v)
    for (int u = 0; u < 20; ++u) im.set(100 + u, 200 + v, 1000 - 5.0f * v, 50 - 5.0f * u, 50 - 4.0f * v);
  for (int v = 0; v < 10; ++v)
    for (int u = 0; u < 6; ++u) im.set(107 + u, 180 + v, 1010, 10 - 4.0f * u, 250 - 19.0f * v);
  // a neighbour standing beside, not on it
  for (int v = 0; v < 10; ++v)
    for (int u = 0; u < 6; ++u) im.set(300 + u, 180 + v, 1000, -400 - 4.0f * u, 250 - 19.0f * v);
  Labeler l(LabelConfig{}, kScale);
  l.label(im.mask.data(), im.vtx);
  EXPECT_EQ(l.stacked_joins(), 1u);
  ASSERT_EQ(l.clusters().size(), 2u);
  EXPECT_EQ(l.cluster_at(110, 205), l.cluster_at(109, 185));
  EXPECT_NE(l.cluster_at(110, 205), l.cluster_at(302, 185));
  const Cluster& king = l.clusters()[static_cast<std::size_t>(l.cluster_at(110, 205))];
  EXPECT_EQ(king.pixels, 200u + 60u);
  EXPECT_NEAR(king.max_h_mm, 250.0f, 1e-3);
}

TEST(Labeling, TooManyClustersAreCountedNotAllocated) {
  Image im;
  for (int v = 0; v < kHeight; v += 2)
    for (int u = 0; u < kWidth; u += 2) im.set(u, v, 1000, -float(u), 30);
  LabelConfig c;
  c.max_clusters = 100;
  Labeler l(c, kScale);
  l.label(im.mask.data(), im.vtx);
  EXPECT_TRUE(l.overflow());
  EXPECT_EQ(l.clusters().size(), 100u);
}

}  // namespace
}  // namespace kp
