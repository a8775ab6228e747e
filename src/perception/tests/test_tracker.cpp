// Unit tests of stage 6: a robot driving straight, stopping, two robots passing, a lost track, the frames.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "kp/tracker.hpp"

namespace kp {
namespace {

constexpr std::uint32_t kFrameTicks = 2'000'000;  // 30 Hz on the 60 MHz device clock

// A robot detection whose centroid is at (x, y) in the robot frame, seen from the origin.
Detection robot_at(float x, float y) {
  Detection d;
  d.cls = ElementClass::kRobot;
  d.robot_x_mm = x;
  d.robot_y_mm = y;
  d.nearest_x_mm = x;
  d.nearest_y_mm = y;
  return d;
}

TrackConfig centroid() {
  TrackConfig c;
  c.centre = TrackCentre::kCentroid;
  return c;
}

// 1 m/s along +y with `noise_mm` of independent measurement noise, tracked with cfg; returns the velocity
// errors from the 16th frame on (mm/s), after checking one id and its age all along.
std::vector<float> straight_drive_errors(const TrackConfig& cfg, float noise_mm) {
  Tracker t(cfg);
  std::mt19937 rng(4);
  std::normal_distribution<float> noise(0.0f, noise_mm);
  std::uint8_t id = 0;
  std::vector<float> errors;
  for (int k = 0; k < 90; ++k) {
    std::vector<Detection> d{robot_at(2000.0f + noise(rng), -500.0f + 1000.0f * k / 30.0f + noise(rng))};
    t.update(1000u + kFrameTicks * static_cast<std::uint32_t>(k), d, std::nullopt);
    EXPECT_NE(d[0].track_id, 0) << k;
    if (k == 0) id = d[0].track_id;
    EXPECT_EQ(d[0].track_id, id) << k;
    EXPECT_EQ(d[0].track_age, static_cast<std::uint32_t>(k));
    if (k >= 15) errors.push_back(std::hypot(d[0].vx_mm_s, d[0].vy_mm_s - 1000.0f));
  }
  std::sort(errors.begin(), errors.end());
  return errors;
}

// At the default noise values (chosen on the tracking bench, whose centroids move 1.6 mm from frame to
// frame besides the robot's motion) and 3 mm of noise: velocity error at most 75 mm/s in the median and 150
// mm/s at the 90th percentile (measured: 56 and 106). With 30 mm of noise, a measurement sigma of 30 mm and
// a process noise of 1000 mm/s^2: at most 75 and 150 (measured: 54 and 97).
TEST(Tracker, AStraightDriveGivesOneIdAndItsVelocity) {
  const std::vector<float> e = straight_drive_errors(centroid(), 3.0f);
  EXPECT_LE(e[e.size() / 2], 75.0f);
  EXPECT_LE(e[e.size() * 9 / 10], 150.0f);
  TrackConfig noisy = centroid();
  noisy.measurement_sigma_mm = 30.0;
  noisy.accel_sigma_mm_s2 = 1000.0;
  const std::vector<float> n = straight_drive_errors(noisy, 30.0f);
  EXPECT_LE(n[n.size() / 2], 75.0f);
  EXPECT_LE(n[n.size() * 9 / 10], 150.0f);
}

// A robot that stops: its velocity falls to zero within a second.
TEST(Tracker, AStopBringsTheVelocityToZero) {
  Tracker t(centroid());
  float y = 0.0f;
  Detection last;
  for (int k = 0; k < 90; ++k) {
    if (k < 45) y += 800.0f / 30.0f;
    std::vector<Detection> d{robot_at(1500.0f, y)};
    t.update(kFrameTicks * static_cast<std::uint32_t>(k + 1), d, std::nullopt);
    last = d[0];
  }
  EXPECT_NEAR(last.vy_mm_s, 0.0f, 50.0f);
}

// Two robots passing 600 mm apart in opposite directions keep their ids.
TEST(Tracker, TwoRobotsPassingKeepTheirIds) {
  Tracker t(centroid());
  std::uint8_t a = 0, b = 0;
  for (int k = 0; k < 60; ++k) {
    const float s = 1000.0f * k / 30.0f;
    std::vector<Detection> d{robot_at(1800.0f, -1000.0f + s), robot_at(2400.0f, 1000.0f - s)};
    t.update(kFrameTicks * static_cast<std::uint32_t>(k + 1), d, std::nullopt);
    if (k == 0) {
      a = d[0].track_id;
      b = d[1].track_id;
      EXPECT_NE(a, b);
    }
    EXPECT_EQ(d[0].track_id, a) << k;
    EXPECT_EQ(d[1].track_id, b) << k;
  }
  ASSERT_EQ(t.tracks().size(), 2u);
}

// Unseen for up to max_missed frames the track coasts and is found again; longer, a new id begins.
TEST(Tracker, ATrackCoastsThenIsDroppedAndANewOneBegins) {
  TrackConfig c = centroid();
  c.max_missed = 5;
  Tracker t(c);
  std::uint32_t ts = 0;
  const auto frame = [&](bool seen, float y) {
    std::vector<Detection> d;
    if (seen) d.push_back(robot_at(2000.0f, y));
    t.update(ts += kFrameTicks, d, std::nullopt);
    return d.empty() ? std::uint8_t{0} : d[0].track_id;
  };
  const std::uint8_t first = frame(true, 0.0f);
  for (int k = 0; k < 5; ++k) frame(true, 0.0f);
  for (int k = 0; k < 5; ++k) frame(false, 0.0f);
  EXPECT_EQ(frame(true, 0.0f), first) << "re-acquired after 5 missed frames";
  for (int k = 0; k < 6; ++k) frame(false, 0.0f);
  EXPECT_TRUE(t.tracks().empty());
  EXPECT_NE(frame(true, 0.0f), first);
}

// With a pose the track is in the field frame: our own motion does not show in the robot's velocity.
TEST(Tracker, OurOwnMotionIsTakenOutThroughThePose) {
  Tracker t(centroid());
  Detection last;
  for (int k = 0; k < 60; ++k) {
    const float ours = 150.0f + 500.0f * k / 30.0f;  // we drive +x at 0.5 m/s towards a still robot
    std::vector<Detection> d{robot_at(2500.0f - ours, 0.0f)};
    t.update(kFrameTicks * static_cast<std::uint32_t>(k + 1), d, Pose2D{ours, 1050.0f, 0.0f});
    last = d[0];
  }
  EXPECT_NEAR(last.vx_mm_s, 0.0f, 30.0f);
  EXPECT_NEAR(t.tracks()[0].x_mm, 2500.0, 20.0);
}

// Seen from one side, the centre lies behind the nearest point by half the width; elements are not
// tracked; a gap in the device clock longer than max_gap_s starts again.
TEST(Tracker, TheCentreElementsAndGaps) {
  Tracker t{TrackConfig{}};
  Detection r = robot_at(1900.0f, 0.0f);
  r.nearest_x_mm = 1800.0f;
  r.width_mm = 300.0f;
  Detection pawn;
  std::vector<Detection> d{r, pawn};
  t.update(kFrameTicks, d, std::nullopt);
  ASSERT_EQ(t.tracks().size(), 1u);
  EXPECT_NEAR(t.tracks()[0].x_mm, 1950.0, 1e-3);
  EXPECT_EQ(d[1].track_id, 0);
  const std::uint8_t id = d[0].track_id;
  d = {r};
  t.update(kFrameTicks + 60'000'000u, d, std::nullopt);  // 1 s later
  EXPECT_NE(d[0].track_id, id);
}

// The shifted centroid: the track's centre is the centroid moved by the smoothed offset to the nearest point
// plus half the width, so a steady centroid keeps the velocity steady while the nearest point jumps by up to
// 40 mm from frame to frame, and the centre comes to where the nearest point says on average.
TEST(Tracker, TheShiftedCentroidTakesItsPlaceFromTheNearestPointAndItsMotionFromTheCentroid) {
  Tracker t{TrackConfig{}};
  ASSERT_EQ(TrackConfig{}.centre, TrackCentre::kShiftedCentroid);  // (the default)
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> jump(-40.0f, 40.0f);
  std::vector<float> errors;
  Detection last;
  for (int k = 0; k < 240; ++k) {
    const float x = 1500.0f + 500.0f * k / 30.0f;  // 0.5 m/s away from us
    Detection r = robot_at(x, 0.0f);               // the centroid, 100 mm in front of the middle
    r.width_mm = 300.0f;
    r.nearest_x_mm = x - 50.0f + jump(rng);  // the nearest point plus half the width: the middle +- 40
    std::vector<Detection> d{r};
    t.update(kFrameTicks * static_cast<std::uint32_t>(k + 1), d, std::nullopt);
    if (k >= 15) errors.push_back(std::hypot(d[0].vx_mm_s - 500.0f, d[0].vy_mm_s));
    last = d[0];
  }
  std::sort(errors.begin(), errors.end());
  EXPECT_LE(errors[errors.size() * 9 / 10], 30.0f);
  EXPECT_NEAR(last.track_x_mm, 1500.0f + 500.0f * 239 / 30.0f + 100.0f, 20.0f);
  // each other centre reads its own fields
  for (const auto& [centre, x] : {std::pair{TrackCentre::kMedian, 1910.0f},
                                  {TrackCentre::kTrimmedMean, 1920.0f},
                                  {TrackCentre::kTop, 1990.0f},
                                  {TrackCentre::kCentroid, 1900.0f}}) {
    TrackConfig c;
    c.centre = centre;
    Tracker one(c);
    Detection r = robot_at(1900.0f, 0.0f);
    r.median_x_mm = 1910.0f;
    r.trimmed_x_mm = 1920.0f;
    r.top_x_mm = 1990.0f;
    std::vector<Detection> d{r};
    one.update(kFrameTicks, d, std::nullopt);
    EXPECT_NEAR(one.tracks()[0].x_mm, x, 1e-3) << track_centre_name(centre);
  }
}

}  // namespace
}  // namespace kp
