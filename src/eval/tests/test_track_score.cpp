// Unit tests of the tracking scores: velocity errors by speed, id switches, fragmentations, start latency.
#include <gtest/gtest.h>

#include <vector>

#include "kp/track_score.hpp"

namespace kp {
namespace {

// A robot standing for `still` frames, then driving along x at speed_mm_s for `moving` frames, tracked with
// id 1 from the first frame and reporting velocity reported(f) in frame f.
template <typename F>
std::vector<TrackObservation> drive(int still, int moving, float speed_mm_s, F reported) {
  std::vector<TrackObservation> out;
  for (int f = 0; f < still + moving; ++f) {
    TrackObservation o;
    o.true_vx_mm_s = f < still ? 0.0f : speed_mm_s;
    o.matched = true;
    o.track_id = 1;
    o.track_age = static_cast<std::uint32_t>(f);
    o.vx_mm_s = reported(f);
    out.push_back(o);
  }
  return out;
}

TEST(TrackScore, VelocityErrorsAreBinnedByTheTrueSpeedOnceTheTrackSettled) {
  TrackScore s;
  score_track(drive(10, 20, 900.0f, [](int f) { return f < 10 ? 0.0f : 800.0f; }), {}, s);
  EXPECT_EQ(s.robot_frames, 30);
  EXPECT_EQ(s.tracked_frames, 30);
  EXPECT_EQ(s.velocity_error_mm_s[0].size(), 5u);   // frames 5-9: age 5 on, standing
  ASSERT_EQ(s.velocity_error_mm_s[3].size(), 20u);  // 900 mm/s: the top bin
  EXPECT_FLOAT_EQ(s.velocity_error_mm_s[3].front(), 100.0f);
  EXPECT_EQ(s.id_switches, 0);
  EXPECT_EQ(s.fragmentations, 0);
}

TEST(TrackScore, AStartIsRightWhenItsVelocityGetsWithinTheLimitAndStaysThere) {
  TrackScore s;
  // 1 m/s from frame 10; the track reads 0, 200, ..., then 1000 from frame 15 on, except one bad frame 13
  score_track(
      drive(10, 30, 1000.0f,
            [](int f) { return f < 10 ? 0.0f : (f == 12 ? 950.0f : std::min(1000.0f, 200.0f * (f - 10))); }),
      {}, s);
  EXPECT_EQ(s.motion_starts, 1);
  ASSERT_EQ(s.start_latency_frames.size(), 1u);
  EXPECT_FLOAT_EQ(s.start_latency_frames[0], 5.0f);  // frame 14 reads 800 (200 off), frame 15 1000
  EXPECT_EQ(s.starts_within_target, 1);
  TrackScore late;
  score_track(drive(10, 30, 1000.0f, [](int f) { return f < 17 ? 0.0f : 1000.0f; }), {}, late);
  ASSERT_EQ(late.start_latency_frames.size(), 1u);
  EXPECT_FLOAT_EQ(late.start_latency_frames[0], 7.0f);
  EXPECT_EQ(late.starts_within_target, 0);
  TrackScore never;  // wrong again in its last frame: never right for good
  score_track(drive(10, 30, 1000.0f, [](int f) { return f == 39 ? 0.0f : 1000.0f; }), {}, never);
  EXPECT_EQ(never.motion_starts, 1);
  EXPECT_TRUE(never.start_latency_frames.empty());
}

TEST(TrackScore, IdSwitchesAndFragmentationsAreCounted) {
  auto frames = drive(30, 0, 0.0f, [](int) { return 0.0f; });
  frames[10].matched = false;  // a gap, the same id after it: a fragmentation
  for (int f = 20; f < 30; ++f) frames[static_cast<std::size_t>(f)].track_id = 2;  // a switch
  frames[25].visible = false;  // hidden: neither tracked nor a gap
  frames[25].matched = false;
  TrackScore s;
  score_track(frames, {}, s);
  EXPECT_EQ(s.robot_frames, 29);
  EXPECT_EQ(s.tracked_frames, 28);
  EXPECT_EQ(s.fragmentations, 1);
  EXPECT_EQ(s.id_switches, 1);
}

}  // namespace
}  // namespace kp
