// Scoring of tracks against the truth of moving robots: velocity error by speed, id switches and
// fragmentations, and how many frames after a robot starts to move its velocity is right and stays so.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace kp {

/// One frame of one moving true robot: its true velocity, and the robot detection matched to it.
struct TrackObservation {
  float true_vx_mm_s = 0.0f, true_vy_mm_s = 0.0f;  ///< field frame (mm/s)
  bool visible = true;                             ///< at least half of it in view
  bool matched = false;                            ///< a robot detection matched it
  std::uint8_t track_id = 0;                       ///< that detection's track (0: none)
  std::uint32_t track_age = 0;                     ///< frames since its track began (frames)
  float vx_mm_s = 0.0f, vy_mm_s = 0.0f;            ///< that detection's velocity, field frame (mm/s)
  float position_error_mm = 0.0f;                  ///< its track's centre from the true centre (mm)
};

/// What the scoring looks for.
struct TrackScoreConfig {
  std::uint32_t settle_frames = 5;   ///< velocity errors count from this track age on (frames)
  double stable_error_mm_s = 150.0;  ///< a velocity within this of the truth is right (mm/s)
  double moving_mm_s = 50.0;         ///< a robot faster than this is moving (mm/s)
  std::uint32_t start_frames = 5;    ///< the target: right within this many frames of a start (frames)
};

/// Speed bins of the velocity error: up to 250, 500, 750 mm/s and above (true speed).
inline constexpr std::array<double, 4> kSpeedBinTopsMmS = {250.0, 500.0, 750.0, 1e9};

/// Tracking results over robots and constellations.
struct TrackScore {
  std::array<std::vector<float>, 4> velocity_error_mm_s;  ///< per speed bin, tracked frames (mm/s)
  std::vector<float> position_error_mm;                   ///< the tracks' centres, same frames (mm)
  long robot_frames = 0;                    ///< frames with a robot at least half visible (frames)
  long tracked_frames = 0;                  ///< ... matched by a tracked robot detection (frames)
  long id_switches = 0;                     ///< a robot's track id changed from one tracked frame to its next
  long fragmentations = 0;                  ///< a robot tracked again after a visible frame without its track
  long motion_starts = 0;                   ///< a robot started to move (from below moving_mm_s)
  long starts_within_target = 0;            ///< ... and was right within start_frames, and stayed right
  std::vector<float> start_latency_frames;  ///< per start that became right: frames to it (frames)
};

/// Adds one robot's frames, in order, to the score.
void score_track(const std::vector<TrackObservation>& frames, const TrackScoreConfig& cfg, TrackScore& out);

}  // namespace kp
