// Tracking scores: velocity errors binned by the true speed, id continuity, latency after a start.
#include "kp/track_score.hpp"

#include <cmath>

namespace kp {

namespace {

double speed(const TrackObservation& o) {
  return std::hypot(o.true_vx_mm_s, o.true_vy_mm_s);
}

double velocity_error(const TrackObservation& o) {
  return std::hypot(o.vx_mm_s - o.true_vx_mm_s, o.vy_mm_s - o.true_vy_mm_s);
}

bool tracked(const TrackObservation& o) {
  return o.matched && o.track_id != 0;
}

// Whether frame o has a tracked velocity within the limit (a hidden frame neither breaks nor makes it).
bool right(const TrackObservation& o, const TrackScoreConfig& cfg) {
  return !o.visible || (tracked(o) && velocity_error(o) <= cfg.stable_error_mm_s);
}

// Id switches, fragmentations and the velocity errors of settled tracks.
void score_continuity(const std::vector<TrackObservation>& frames, const TrackScoreConfig& cfg,
                      TrackScore& out) {
  std::uint8_t last_id = 0;
  bool gap = false;
  for (const TrackObservation& o : frames) {
    if (!o.visible) continue;
    ++out.robot_frames;
    if (!tracked(o)) {
      gap = last_id != 0;
      continue;
    }
    ++out.tracked_frames;
    out.id_switches += last_id != 0 && o.track_id != last_id ? 1 : 0;
    out.fragmentations += gap ? 1 : 0;
    gap = false;
    last_id = o.track_id;
    if (o.track_age < cfg.settle_frames) continue;
    std::size_t bin = 0;
    while (speed(o) > kSpeedBinTopsMmS[bin]) ++bin;
    out.velocity_error_mm_s[bin].push_back(static_cast<float>(velocity_error(o)));
    out.position_error_mm.push_back(o.position_error_mm);
  }
}

// Each start of motion: the first frame from which the velocity is right until the robot stops (or the end).
void score_starts(const std::vector<TrackObservation>& frames, const TrackScoreConfig& cfg, TrackScore& out) {
  for (std::size_t i = 1; i < frames.size(); ++i) {
    if (speed(frames[i - 1]) >= cfg.moving_mm_s || speed(frames[i]) < cfg.moving_mm_s) continue;
    std::size_t end = i;
    while (end < frames.size() && speed(frames[end]) >= cfg.moving_mm_s) ++end;
    ++out.motion_starts;
    std::size_t from = end;  // right from here to the end of the motion
    while (from > i && right(frames[from - 1], cfg)) --from;
    if (from == end) continue;  // not right by the time it stops
    out.start_latency_frames.push_back(static_cast<float>(from - i));
    out.starts_within_target += from - i <= cfg.start_frames ? 1 : 0;
  }
}

}  // namespace

void score_track(const std::vector<TrackObservation>& frames, const TrackScoreConfig& cfg, TrackScore& out) {
  score_continuity(frames, cfg, out);
  score_starts(frames, cfg, out);
}

}  // namespace kp
