// Stage 6: robots and obstacles tracked over frames by a constant-velocity Kalman filter (the paper's future
// work): an id, a velocity and an age for each robot detection.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <utility>

#include "kp/types.hpp"

namespace kp {

/// Where a robot detection's measured centre comes from.
enum class TrackCentre : std::uint8_t {
  kCentroid = 0,              ///< the mean of its visible pixels (on the face towards the sensor)
  kNearestPlusHalfWidth = 1,  ///< its nearest point, pushed back along the line of sight by half its width
  kMedian = 2,                ///< the median of its points' x and of their y, top view
  kTrimmedMean = 3,           ///< the mean of its points inside both inter-quartile ranges, top view
  kShiftedCentroid = 4,       ///< the centroid moved by the track's smoothed offset from the centroid to the
                              ///< nearest point plus half the width: the one's steadiness, the other's place
  kTop = 5,                   ///< the middle of its top, the beacon support (31 mm behind its visible face)
};
inline constexpr int kTrackCentreCount = 6;

std::string_view track_centre_name(TrackCentre c);
/// Whether a centre is computed from a robot's points (the median, the inter-quartile mean, the top).
inline bool centre_needs_points(TrackCentre c) {
  return c == TrackCentre::kMedian || c == TrackCentre::kTrimmedMean || c == TrackCentre::kTop;
}

/// Parameters of the tracker.
struct TrackConfig {
  bool enabled = true;
  TrackCentre centre = TrackCentre::kShiftedCentroid;
  double offset_smoothing = 0.01;     ///< shifted centroid: the offset's share of each new frame (0-1)
  double accel_sigma_mm_s2 = 5000.0;  ///< the filter's process noise: white acceleration (mm/s^2)
  double measurement_sigma_mm = 5.0;  ///< the measured centre's noise (mm)
  double gate_mm = 350.0;             ///< a detection joins a track within this of its prediction (mm) ...
  double gate_sigmas = 3.0;           ///< ... or this many of the prediction's sigmas, if more
  int max_missed = 5;                 ///< a track not seen for more frames than this is dropped (frames)
  double max_gap_s = 0.5;             ///< a longer gap between frames drops every track (s)
  double initial_speed_sigma_mm_s = 1000.0;  ///< a new track's velocity uncertainty (mm/s)
};

/// One track: state and covariance per axis (x, y independent), in the frame the detections were tracked in.
struct Track {
  std::uint8_t id = 0;  ///< 1-255 (0: none)
  double x_mm = 0.0, vx_mm_s = 0.0, y_mm = 0.0, vy_mm_s = 0.0;
  double offset_x_mm = 0.0, offset_y_mm = 0.0;  ///< shifted centroid: the smoothed offset (mm)
  std::array<double, 3> px{}, py{};             ///< covariance [pp, pv, vv] per axis (mm^2, mm^2/s, mm^2/s^2)
  std::uint32_t age = 0;                        ///< frames since it began (frames)
  int missed = 0;                               ///< frames in a row without a detection (frames)
};

/// Tracks the robot detections of successive frames; every buffer fixed, no allocation.
class Tracker {
 public:
  static constexpr std::size_t kMaxTracks = 8;

  explicit Tracker(const TrackConfig& cfg) : cfg_(cfg) {}

  /// One frame (device clock: 60 MHz ticks, the exposure's): predicts every track to it, matches the robot
  /// detections (nearest first, within the gate), updates, starts tracks for the rest, drops the lost, and
  /// writes each robot detection's track id, velocity and age. Tracks the field frame with a pose, else the
  /// robot frame (where our own motion is not taken out); a change between the two starts again.
  void update(std::uint32_t device_timestamp, std::span<Detection> dets, const std::optional<Pose2D>& pose);
  /// Forgets every track (a new recording or a reopened device).
  void reset();

  std::span<const Track> tracks() const { return {tracks_.data(), count_}; }

 private:
  void predict(double dt_s);
  /// A detection's centre: where it is matched to tracks (and what the offset moves to), and the base the
  /// track's offset is added to (the same unless the centroid is shifted), in the tracked frame (mm).
  struct Measured {
    double x = 0.0, y = 0.0, base_x = 0.0, base_y = 0.0;
  };
  void correct(Track& t, const Measured& z) const;
  void start(const Measured& z, Detection& d);
  void drop_lost();
  Measured measured_centre(const Detection& d, const std::optional<Pose2D>& pose) const;

  TrackConfig cfg_;
  std::array<Track, kMaxTracks> tracks_{};
  std::size_t count_ = 0;
  std::uint8_t next_id_ = 1;
  std::optional<std::uint32_t> last_ts_;
  bool field_frame_ = false;
};

}  // namespace kp
