// Stage 6: a constant-velocity Kalman filter per track and axis, nearest-first gating, ids and loss.
#include "kp/tracker.hpp"

#include <algorithm>
#include <cmath>

#include "kp/field_filter.hpp"

namespace kp {

namespace {
constexpr double kTicksPerSecond = 60e6;  // the Kinect's device clock
}  // namespace

std::string_view track_centre_name(TrackCentre c) {
  switch (c) {
    case TrackCentre::kCentroid:
      return "centroid";
    case TrackCentre::kNearestPlusHalfWidth:
      return "nearest_plus_half_width";
    case TrackCentre::kMedian:
      return "median";
    case TrackCentre::kTrimmedMean:
      return "trimmed_mean";
    case TrackCentre::kShiftedCentroid:
      return "shifted_centroid";
    case TrackCentre::kTop:
      return "top";
  }
  return "unknown";
}

void Tracker::reset() {
  count_ = 0;
  last_ts_.reset();
}

// The robot's centre as measured in this frame, in the tracked frame (field with a pose).
Tracker::Measured Tracker::measured_centre(const Detection& d, const std::optional<Pose2D>& pose) const {
  float rx = d.robot_x_mm, ry = d.robot_y_mm;  // the centroid
  const float bx = rx, by = ry;
  switch (cfg_.centre) {
    case TrackCentre::kCentroid:
      break;
    case TrackCentre::kNearestPlusHalfWidth:
    case TrackCentre::kShiftedCentroid: {
      // seen from one side, the centre lies behind the visible face: half the width behind the nearest point
      const float n = std::max(1.0f, std::hypot(d.nearest_x_mm, d.nearest_y_mm));
      rx = d.nearest_x_mm + 0.5f * d.width_mm * d.nearest_x_mm / n;
      ry = d.nearest_y_mm + 0.5f * d.width_mm * d.nearest_y_mm / n;
      break;
    }
    case TrackCentre::kMedian:
      rx = d.median_x_mm;
      ry = d.median_y_mm;
      break;
    case TrackCentre::kTrimmedMean:
      rx = d.trimmed_x_mm;
      ry = d.trimmed_y_mm;
      break;
    case TrackCentre::kTop:
      rx = d.top_x_mm;
      ry = d.top_y_mm;
      break;
  }
  const bool shifted = cfg_.centre == TrackCentre::kShiftedCentroid;
  if (!pose) return {rx, ry, shifted ? bx : rx, shifted ? by : ry};
  Measured m;
  const PoseTransform tf(*pose);
  float fx = 0.0f, fy = 0.0f;
  tf.to_field(rx, ry, fx, fy);
  m.x = m.base_x = fx;
  m.y = m.base_y = fy;
  if (shifted) {
    tf.to_field(bx, by, fx, fy);
    m.base_x = fx;
    m.base_y = fy;
  }
  return m;
}

// x' = x + v dt, v' = v; P' = F P F^T + Q with white acceleration a: Q = a^2 [dt^4/4, dt^3/2; dt^3/2, dt^2].
void Tracker::predict(double dt_s) {
  const double q = cfg_.accel_sigma_mm_s2 * cfg_.accel_sigma_mm_s2;
  const double dt2 = dt_s * dt_s;
  const auto axis = [&](double& p, double v, std::array<double, 3>& c) {
    p += v * dt_s;
    const double pp = c[0] + 2.0 * dt_s * c[1] + dt2 * c[2] + q * dt2 * dt2 / 4.0;
    const double pv = c[1] + dt_s * c[2] + q * dt2 * dt_s / 2.0;
    const double vv = c[2] + q * dt2;
    c = {pp, pv, vv};
  };
  for (std::size_t i = 0; i < count_; ++i) {
    Track& t = tracks_[i];
    axis(t.x_mm, t.vx_mm_s, t.px);
    axis(t.y_mm, t.vy_mm_s, t.py);
  }
}

// The measurement z of the position: gain K = P H^T / (H P H^T + R) per axis. A shifted centroid first
// moves the track's offset a share of the way to this frame's, and measures the centroid plus the offset.
void Tracker::correct(Track& t, const Measured& m) const {
  const double a = std::clamp(cfg_.offset_smoothing, 0.0, 1.0);
  t.offset_x_mm += a * (m.x - m.base_x - t.offset_x_mm);
  t.offset_y_mm += a * (m.y - m.base_y - t.offset_y_mm);
  const double zx = m.base_x + t.offset_x_mm, zy = m.base_y + t.offset_y_mm;
  const double r = cfg_.measurement_sigma_mm * cfg_.measurement_sigma_mm;
  const auto axis = [&](double& p, double& v, std::array<double, 3>& c, double z) {
    const double s = c[0] + r, kp = c[0] / s, kv = c[1] / s, e = z - p;
    p += kp * e;
    v += kv * e;
    c = {(1.0 - kp) * c[0], (1.0 - kp) * c[1], c[2] - kv * c[1]};
  };
  axis(t.x_mm, t.vx_mm_s, t.px, zx);
  axis(t.y_mm, t.vy_mm_s, t.py, zy);
  t.missed = 0;
}

void Tracker::start(const Measured& z, Detection& d) {
  if (count_ == kMaxTracks) return;  // (more robots than tracks: the rest go untracked)
  Track& t = tracks_[count_++];
  const double r = cfg_.measurement_sigma_mm * cfg_.measurement_sigma_mm;
  const double vv = cfg_.initial_speed_sigma_mm_s * cfg_.initial_speed_sigma_mm_s;
  t = Track{next_id_, z.x, 0.0, z.y, 0.0, z.x - z.base_x, z.y - z.base_y, {r, 0.0, vv}, {r, 0.0, vv}, 0, 0};
  next_id_ = static_cast<std::uint8_t>(next_id_ == 255 ? 1 : next_id_ + 1);
  d.track_id = t.id;
  d.track_age = 0;
}

void Tracker::drop_lost() {
  std::size_t kept = 0;
  for (std::size_t i = 0; i < count_; ++i)
    if (tracks_[i].missed <= cfg_.max_missed) tracks_[kept++] = tracks_[i];
  count_ = kept;
}

void Tracker::update(std::uint32_t device_timestamp, std::span<Detection> dets,
                     const std::optional<Pose2D>& pose) {
  if (!cfg_.enabled) return;
  const double dt =
      last_ts_ ? static_cast<std::uint32_t>(device_timestamp - *last_ts_) / kTicksPerSecond : 0.0;
  if (!last_ts_ || dt <= 0.0 || dt > cfg_.max_gap_s || pose.has_value() != field_frame_) count_ = 0;
  last_ts_ = device_timestamp;
  field_frame_ = pose.has_value();
  if (count_ > 0) predict(dt);
  for (std::size_t i = 0; i < count_; ++i) {
    ++tracks_[i].missed;
    ++tracks_[i].age;
  }
  // nearest pairs first: each detection and each track once
  std::array<bool, Tracker::kMaxTracks> taken{};
  std::array<Measured, kMaxDetections> z{};
  std::array<bool, kMaxDetections> matched{};
  for (std::size_t d = 0; d < dets.size(); ++d)
    if (dets[d].cls == ElementClass::kRobot) z[d] = measured_centre(dets[d], pose);
  for (;;) {
    double best = 1e300;
    std::size_t bd = dets.size(), bt = count_;
    for (std::size_t d = 0; d < dets.size(); ++d) {
      if (dets[d].cls != ElementClass::kRobot || matched[d]) continue;
      for (std::size_t t = 0; t < count_; ++t) {
        if (taken[t]) continue;
        const Track& tr = tracks_[t];
        const double dist = std::hypot(z[d].x - tr.x_mm, z[d].y - tr.y_mm);
        const double sigma =
            std::sqrt(std::max(tr.px[0], tr.py[0]) + cfg_.measurement_sigma_mm * cfg_.measurement_sigma_mm);
        if (dist > std::max(cfg_.gate_mm, cfg_.gate_sigmas * sigma) || dist >= best) continue;
        best = dist;
        bd = d;
        bt = t;
      }
    }
    if (bd == dets.size()) break;
    matched[bd] = taken[bt] = true;
    correct(tracks_[bt], z[bd]);
    dets[bd].track_id = tracks_[bt].id;
  }
  drop_lost();
  for (std::size_t d = 0; d < dets.size(); ++d)
    if (dets[d].cls == ElementClass::kRobot && !matched[d]) start(z[d], dets[d]);
  for (Detection& d : dets) {  // each tracked detection's velocity and age
    if (d.track_id == 0) continue;
    for (std::size_t t = 0; t < count_; ++t) {
      if (tracks_[t].id != d.track_id) continue;
      d.track_x_mm = static_cast<float>(tracks_[t].x_mm);
      d.track_y_mm = static_cast<float>(tracks_[t].y_mm);
      d.vx_mm_s = static_cast<float>(tracks_[t].vx_mm_s);
      d.vy_mm_s = static_cast<float>(tracks_[t].vy_mm_s);
      d.track_age = tracks_[t].age;
    }
  }
}

}  // namespace kp
