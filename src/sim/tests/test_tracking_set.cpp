// Unit tests of the tracking set: paths as driven, robots kept on the field and in view, per-frame truth.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "kp/field_filter.hpp"
#include "kp/tracking_set.hpp"

namespace kp {
namespace {

TEST(TrackingSet, APathAcceleratesTurnsAndStopsAsItsSegmentsSay) {
  // 0.5 s still, then 1 m/s straight along +x at 2 m/s^2 until 2 s, then a stop
  const EnemyPath p{{1000.0f, 500.0f, 0.0f}, 2000.0, {{0.5, 0.0, 0.0}, {2.0, 1000.0, 0.0}}};
  const std::vector<PathSample> s = sample_path(p, 90, 1.0 / 30.0);
  ASSERT_EQ(s.size(), 90u);
  EXPECT_FLOAT_EQ(s[15].vx_mm_s, 0.0f);      // 0.5 s: not moving yet
  EXPECT_NEAR(s[21].vx_mm_s, 400.0f, 3.0f);  // 0.2 s later at 2 m/s^2
  EXPECT_NEAR(s[45].vx_mm_s, 1000.0f, 1.0f);
  EXPECT_NEAR(s[89].vx_mm_s, 0.0f, 1.0f);  // stopped 0.5 s after 2 s
  // the distance: 0.25 m speeding up, 1 m/s for 1.0 s, 0.25 m braking
  EXPECT_NEAR(s[89].pose.x_mm, 1000.0f + 250.0f + 1000.0f + 250.0f, 5.0f);
  EXPECT_NEAR(s[89].pose.y_mm, 500.0f, 0.5f);
  // an arc at 1 rad/s: the heading turns with it
  const EnemyPath arc{{1000.0f, 500.0f, 0.0f}, 2000.0, {{3.0, 500.0, 1.0}}};
  const std::vector<PathSample> a = sample_path(arc, 31, 1.0 / 30.0);
  EXPECT_NEAR(a[30].pose.heading_rad, 1.0f, 1e-3f);
}

TEST(TrackingSet, RobotsStayOnTheFieldInViewAndWithinOneMetrePerSecond) {
  std::vector<SimScene> set;
  ASSERT_TRUE(make_scene_set("tracking", 1, 3, set));
  ASSERT_EQ(set.size(), 3u);
  for (std::size_t k = 0; k < set.size(); ++k) {
    const SimScene& s = set[k];
    ASSERT_EQ(s.frames.size(), 90u);
    const std::size_t robots = k % 2 == 0 ? 2u : 1u;
    double fastest = 0.0;
    for (const FrameState& st : s.frames) {
      ASSERT_EQ(st.objects.size(), robots);
      for (const MovingTruth& m : st.objects) {
        EXPECT_EQ(s.scene.truth[static_cast<std::size_t>(m.index)].cls, ElementClass::kRobot);
        EXPECT_GT(m.x_mm, 100.0f);
        EXPECT_LT(m.x_mm, 2900.0f);
        EXPECT_GT(m.y_mm, 100.0f);
        EXPECT_LT(m.y_mm, 2000.0f);
        float rx = 0.0f, ry = 0.0f;
        PoseTransform(st.true_pose).to_robot(m.x_mm, m.y_mm, rx, ry);
        EXPECT_LT(std::fabs(std::atan2(ry, rx)), 26.0 * 3.14159 / 180.0);
        fastest = std::max(fastest, std::hypot(double{m.vx_mm_s}, double{m.vy_mm_s}));
      }
    }
    EXPECT_LE(fastest, 1000.5);
    EXPECT_GT(fastest, 300.0);  // every robot drives at least once
    // our own robot drives too
    EXPECT_GT(std::hypot(s.frames.back().true_pose.x_mm - s.frames.front().true_pose.x_mm,
                         s.frames.back().true_pose.y_mm - s.frames.front().true_pose.y_mm),
              500.0f);
  }
}

TEST(TrackingSet, AFramesSceneHasEveryRobotWhereItsTruthSays) {
  std::vector<SimScene> set;
  ASSERT_TRUE(make_scene_set("tracking", 2, 1, set));
  const SimScene& s = set[0];
  for (const std::size_t f : {0u, 45u, 89u}) {
    const Scene sc = scene_at_frame(s, f);
    EXPECT_FLOAT_EQ(sc.pose.x_mm, s.frames[f].true_pose.x_mm);
    for (const MovingTruth& m : s.frames[f].objects) {
      const TrueObject& t = sc.truth[static_cast<std::size_t>(m.index)];
      EXPECT_NEAR(t.x_mm, m.x_mm, 0.01f);
      EXPECT_NEAR(t.y_mm, m.y_mm, 0.01f);
      // the beacon mast stands on the robot's centre
      bool mast = false;
      for (const SceneCylinder& c : sc.cylinders)
        mast = mast || (c.truth == m.index && c.radius_mm == 40.0f &&
                        std::hypot(c.x_mm - m.x_mm, c.y_mm - m.y_mm) < 0.1f);
      EXPECT_TRUE(mast) << "frame " << f;
    }
  }
}

}  // namespace
}  // namespace kp
