// The pipeline in one readable function, like the paper's figure 2.
#include "kp/pipeline.hpp"

#include <chrono>

namespace kp {

namespace {
using Clock = std::chrono::steady_clock;
std::uint32_t us_since(Clock::time_point t0) {
  return static_cast<std::uint32_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - t0).count());
}
}  // namespace

Pipeline::Pipeline(const PipelineConfig& cfg)
    : cfg_(cfg),
      model_(cfg.device),
      rays_(model_, cfg.mount),
      floor_(cfg.floor),
      labeler_(cfg.label, cfg.device.depth_scale_cm),
      classifier_(cfg.classify, cfg.device.depth_scale_cm, cfg.label.max_clusters),
      mask_(kPixels),
      bits_(kHeight) {}

const std::uint8_t* Pipeline::mask() const {
  if (!mask_current_) mask_bytes_from_bits(bits_.data(), mask_.data());
  mask_current_ = true;
  return mask_.data();
}

const FrameResult& Pipeline::process(const std::uint16_t* raw, std::uint32_t device_timestamp,
                                     const std::optional<Pose2D>& pose) {
  FrameResult& r = result_;
  r.device_timestamp = device_timestamp;
  r.pose = pose;
  const auto t0 = Clock::now();

  // 1-3a. Depth and mount are per-pixel tables (depth_model, mount); the floor the sensor sees right now.
  r.floor = floor_.fit(raw, model_, rays_);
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
  r.timing.classify_us = us_since(t3);
  r.timing.total_us = us_since(t0);
  return r;
}

}  // namespace kp
