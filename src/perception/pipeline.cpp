// The pipeline in one readable function, like the paper's figure 2.
#include "kp/pipeline.hpp"

#include <chrono>
#include <cmath>
#include <numbers>

namespace kp {

namespace {
using Clock = std::chrono::steady_clock;
double tilt_deg(const FloorPlane& p) {
  return std::atan(std::hypot(double{p.a}, double{p.b})) * 180.0 / std::numbers::pi;
}
std::uint32_t us_since(Clock::time_point t0) {
  return static_cast<std::uint32_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - t0).count());
}
}  // namespace

Pipeline::Pipeline(const PipelineConfig& cfg)
    : cfg_(cfg),
      model_(cfg.device),
      rays_(model_, cfg.mount),
      attitude_(cfg.attitude, cfg.mount),
      aimed_{cfg.mount.pitch_deg, cfg.mount.roll_deg},
      floor_(cfg.floor),
      labeler_(cfg.label, cfg.device.depth_scale_cm),
      classifier_(cfg.classify, cfg.device.depth_scale_cm, cfg.label.max_clusters),
      tracker_(cfg.track),
      mask_(kPixels),
      bits_(kHeight) {
  classifier_.set_robot_centres(cfg.track.enabled && centre_needs_points(cfg.track.centre));
}

const std::uint8_t* Pipeline::mask() const {
  if (!mask_current_) mask_bytes_from_bits(bits_.data(), mask_.data());
  mask_current_ = true;
  return mask_.data();
}

void Pipeline::aim(const Attitude& a) {
  if (a.pitch_deg == aimed_.pitch_deg && a.roll_deg == aimed_.roll_deg) return;
  MountConfig m = cfg_.mount;
  m.pitch_deg = a.pitch_deg;
  m.roll_deg = a.roll_deg;
  rays_.aim(m);
  aimed_ = a;
}

// The floor fit around the frame's aim. Where the floor aims the frames (fused, floor), a floor fitted more
// than attitude.refit_tilt_deg from the aim, or found beyond floor.max_tilt_deg or floor.max_offset_mm of it
// (and so not accepted), says the aim was that far off: the floor is fitted again with the rays aimed at it,
// up to attitude.refits times; failing that, once at the configured mount.
void Pipeline::fit_floor(const std::uint16_t* raw, FrameResult& r) {
  r.floor = floor_.fit(raw, model_, rays_);
  const AttitudeMode mode = cfg_.attitude.mode;
  if (mode != AttitudeMode::kFused && mode != AttitudeMode::kFloor) {
    attitude_.correct(r.floor, rays_.rotation(), r.attitude);
    return;
  }
  const Attitude prior = aimed_;
  for (int k = 0; k < cfg_.attitude.refits; ++k) {
    const bool rejected =
        r.floor.fallback == FloorFallback::kTiltedTooFar || r.floor.fallback == FloorFallback::kOffsetTooFar;
    const FloorPlane& found = rejected ? floor_.found() : r.floor;
    if (!rejected && !(r.floor.fitted && tilt_deg(found) > cfg_.attitude.refit_tilt_deg)) break;
    aim(attitude_.bounded(attitude_from_floor(found, rays_.rotation())));
    ++r.attitude.refits;
    r.floor = floor_.fit(raw, model_, rays_);
  }
  const Attitude configured{cfg_.mount.pitch_deg, cfg_.mount.roll_deg};
  if (!r.floor.fitted && (prior.pitch_deg != configured.pitch_deg || prior.roll_deg != configured.roll_deg)) {
    aim(configured);
    ++r.attitude.refits;
    r.floor = floor_.fit(raw, model_, rays_);
  }
  if (!r.floor.fitted) aim(prior);  // no floor confirmed another aim: the frame keeps the filter's
  r.attitude.aimed = aimed_;
  attitude_.correct(r.floor, rays_.rotation(), r.attitude);
}

const FrameResult& Pipeline::process(const std::uint16_t* raw, std::uint32_t device_timestamp,
                                     const std::optional<Pose2D>& pose, const std::optional<AccelG>& accel) {
  FrameResult& r = result_;
  r.device_timestamp = device_timestamp;
  r.pose = pose;
  const auto t0 = Clock::now();

  // 1-2. Depth and mount are per-pixel tables (depth_model, mount), the rays aimed with the pitch and roll of
  // this frame: the accelerometer's sample fused with the floor of the frames before (attitude). The floor
  // fit takes out small errors itself, so the rays move only by more than attitude.aim_step_deg.
  const Attitude want = attitude_.prior(device_timestamp, accel, r.attitude);
  if (std::fabs(want.pitch_deg - aimed_.pitch_deg) > cfg_.attitude.aim_step_deg ||
      std::fabs(want.roll_deg - aimed_.roll_deg) > cfg_.attitude.aim_step_deg)
    aim(want);
  r.attitude.aimed = aimed_;

  // 3a. The floor the sensor sees right now, searched around that aim; it corrects the attitude.
  fit_floor(raw, r);
  const auto t1 = Clock::now();
  r.timing.floor_us = us_since(t0);

  // 3b. Validity: above the floor, below 350 mm, inside the field (paper 4.1) -> mask + point matrix.
  mask_current_ = false;
  r.filter = filter_field({raw, model_, rays_, r.floor, pose}, cfg_.field, {bits_.data(), vertices_});
  const auto t2 = Clock::now();
  r.timing.filter_us = us_since(t1);

  // 4. RLE + union-find with the 3D test, stacked parts joined (paper 4.2).
  labeler_.label(bits_.data(), vertices_);
  r.stacked_joins = labeler_.stacked_joins();
  r.label_overflow = labeler_.overflow();
  const auto t3 = Clock::now();
  r.timing.label_us = us_since(t2);

  // 5. Height classes and socket circle fit (paper 4.3).
  r.count =
      classifier_.classify(labeler_.runs(), labeler_.clusters(), vertices_, pose, r.detections, r.classify);
  // 6. Robots tracked over frames, on the device clock (the exposure's time).
  tracker_.update(device_timestamp, {r.detections.data(), r.count}, pose);
  r.timing.classify_us = us_since(t3);
  r.timing.total_us = us_since(t0);
  return r;
}

}  // namespace kp
