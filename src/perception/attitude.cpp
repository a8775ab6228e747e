// Stage 2a: pitch and roll from gravity and from the fitted floor, and the per-axis Kalman filter over both.
#include "kp/attitude.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace kp {

namespace {
constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kTicksPerS = 60e6;      // the Kinect's device clock
constexpr double kStartRateDegS = 20.0;  // sigma of the rate when the filter starts (degrees / s)
constexpr double kFrameS = 1.0 / 30.0;   // a frame without its own interval (the first, a repeat)
}  // namespace

std::string_view attitude_source_text(AttitudeSource s) {
  switch (s) {
    case AttitudeSource::kConfigured:
      return "configured";
    case AttitudeSource::kPredicted:
      return "predicted";
    case AttitudeSource::kAccel:
      return "accelerometer";
  }
  return "unknown";
}

std::string_view accel_use_text(AccelUse u) {
  switch (u) {
    case AccelUse::kNone:
      return "none";
    case AccelUse::kZero:
      return "zero";
    case AccelUse::kRejected:
      return "rejected";
    case AccelUse::kUsed:
      return "used";
  }
  return "unknown";
}

Attitude attitude_from_gravity(const Eigen::Vector3d& g) {
  return {std::atan2(-g.z(), std::hypot(g.x(), g.y())) * kRadToDeg, std::atan2(g.x(), -g.y()) * kRadToDeg};
}

Attitude attitude_from_accel(const AccelG& a) {
  return attitude_from_gravity({a.x_g, a.y_g, -a.z_g});
}

Attitude attitude_from_floor(const FloorPlane& p, const Eigen::Matrix3d& r) {
  // the floor's up in the robot frame of r is the plane's normal; gravity is its opposite, in camera axes
  const Eigen::Vector3d up(-p.a, -p.b, 1.0);
  return attitude_from_gravity(-(r.transpose() * up));
}

AttitudeFilter::AttitudeFilter(const AttitudeConfig& cfg, const MountConfig& mount)
    : cfg_(cfg), configured_{mount.pitch_deg, mount.roll_deg} {
  start();
}

void AttitudeFilter::reset() {
  started_ = false;
  start();
}

// The configured mount, as uncertain as attitude.start_sigma_deg says.
void AttitudeFilter::start() {
  const double s0 = cfg_.start_sigma_deg;
  for (Axis* a : {&pitch_, &roll_}) *a = Axis{0.0, 0.0, s0 * s0, 0.0, kStartRateDegS * kStartRateDegS};
  pitch_.angle = configured_.pitch_deg;
  roll_.angle = configured_.roll_deg;
  accel_var_ = cfg_.accel_noise_deg * cfg_.accel_noise_deg;
}

// Fuses the sample when it is near 1 g and within the gate of the prediction, with the noise the floor fits
// measured (never below the configured one).
bool AttitudeFilter::fuse_accel(const AccelG& a, const Attitude& m) {
  const double g = std::sqrt(double{a.x_g} * a.x_g + double{a.y_g} * a.y_g + double{a.z_g} * a.z_g);
  if (std::fabs(g - 1.0) > cfg_.accel_max_dev_g) return false;
  sample_ = m;  // (measured against the floor fit also when the gate leaves it out)
  const double r = std::max(accel_var_, cfg_.accel_noise_deg * cfg_.accel_noise_deg);
  const double gate = cfg_.accel_gate_sigma * cfg_.accel_gate_sigma;
  const double dp = m.pitch_deg - pitch_.angle, dr = m.roll_deg - roll_.angle;
  if (dp * dp > gate * (pitch_.p00 + r) || dr * dr > gate * (roll_.p00 + r)) return false;
  pitch_.update(m.pitch_deg, r);
  roll_.update(m.roll_deg, r);
  return true;
}

// Constant rate over dt: the angular acceleration as white noise (q_acc, degrees^2 / s^4) and the angle's own
// change per frame (q_angle, degrees^2).
void AttitudeFilter::Axis::predict(double dt, double q_acc, double q_angle) {
  angle += rate * dt;
  const double dt2 = dt * dt;
  const double n00 = p00 + 2.0 * dt * p01 + dt2 * p11, n01 = p01 + dt * p11;
  p00 = n00 + q_acc * dt2 * dt2 / 4.0 + q_angle;
  p01 = n01 + q_acc * dt2 * dt / 2.0;
  p11 += q_acc * dt2;
}

// One measurement z of the angle with variance r.
void AttitudeFilter::Axis::update(double z, double r) {
  const double s = p00 + r, k0 = p00 / s, k1 = p01 / s, innovation = z - angle;
  angle += k0 * innovation;
  rate += k1 * innovation;
  const double n00 = (1.0 - k0) * p00, n01 = (1.0 - k0) * p01, n11 = p11 - k1 * p01;
  p00 = n00;
  p01 = n01;
  p11 = n11;
}

Attitude AttitudeFilter::bounded(const Attitude& a) const {
  const double m = cfg_.max_deviation_deg;
  return {std::clamp(a.pitch_deg, configured_.pitch_deg - m, configured_.pitch_deg + m),
          std::clamp(a.roll_deg, configured_.roll_deg - m, configured_.roll_deg + m)};
}

void AttitudeFilter::clamp(Axis& a, double centre) const {
  const double lo = centre - cfg_.max_deviation_deg, hi = centre + cfg_.max_deviation_deg;
  if (a.angle >= lo && a.angle <= hi) return;
  a.angle = std::clamp(a.angle, lo, hi);
  a.rate = 0.0;
}

Attitude AttitudeFilter::prior(std::uint32_t device_timestamp, const std::optional<AccelG>& accel,
                               AttitudeEstimate& est) {
  est = {};
  if (accel) {
    const bool zero = accel->x_g == 0.0f && accel->y_g == 0.0f && accel->z_g == 0.0f;
    est.accel_use = zero ? AccelUse::kZero : AccelUse::kRejected;
    if (!zero) est.accel = attitude_from_accel(*accel);
  }
  if (cfg_.mode == AttitudeMode::kFixed) {
    est.aimed = est.fused = configured_;
    return est.aimed;
  }
  const double dt = started_ ? static_cast<double>(device_timestamp - last_ts_) / kTicksPerS : kFrameS;
  if (dt > cfg_.max_gap_s) start();
  const double step = dt > 0.0 && dt <= cfg_.max_gap_s ? dt : kFrameS;
  started_ = true;
  last_ts_ = device_timestamp;
  const double q_acc = cfg_.accel_process_deg_s2 * cfg_.accel_process_deg_s2;
  const double q_angle = cfg_.angle_noise_deg * cfg_.angle_noise_deg;
  pitch_.predict(step, q_acc, q_angle);
  roll_.predict(step, q_acc, q_angle);
  est.source = AttitudeSource::kPredicted;
  sample_.reset();
  if (est.accel_use == AccelUse::kRejected && cfg_.mode != AttitudeMode::kFloor &&
      fuse_accel(*accel, est.accel)) {
    est.accel_use = AccelUse::kUsed;
    est.source = AttitudeSource::kAccel;
  }
  clamp(pitch_, configured_.pitch_deg);
  clamp(roll_, configured_.roll_deg);
  est.aimed = est.fused = state();
  return est.aimed;
}

void AttitudeFilter::correct(const FloorPlane& floor, const Eigen::Matrix3d& r, AttitudeEstimate& est) {
  const bool use = floor.fitted && (cfg_.mode == AttitudeMode::kFused || cfg_.mode == AttitudeMode::kFloor);
  est.floor_used = use;
  if (!use) {  // a rate the floor does not confirm is not extrapolated into the next frames
    pitch_.rate = roll_.rate = 0.0;
    return;
  }
  const Attitude m = attitude_from_floor(floor, r);
  const double v = cfg_.floor_noise_deg * cfg_.floor_noise_deg;
  pitch_.update(m.pitch_deg, v);
  roll_.update(m.roll_deg, v);
  clamp(pitch_, configured_.pitch_deg);
  clamp(roll_, configured_.roll_deg);
  est.fused = state();
  if (sample_) {  // the sample against the floor: the accelerometer's own noise, averaged over a window
    const double ep = sample_->pitch_deg - pitch_.angle, er = sample_->roll_deg - roll_.angle;
    const double w = 1.0 / std::max(cfg_.accel_noise_window, 1.0);
    accel_var_ += w * ((ep * ep + er * er) / 2.0 - accel_var_);
  }
}

}  // namespace kp
