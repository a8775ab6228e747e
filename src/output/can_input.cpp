// Incoming CAN: pose history stamped on receipt and interpolated to capture times; commands; malformed
// counted.
#include "kp/can_input.hpp"

#include <cmath>
#include <numbers>

namespace kp {

CanInput::Kind CanInput::feed(const kp_can_frame& f, std::int64_t receive_us) {
  if (f.id == ((base_ + KP_CAN_POSE) & 0x7FFu)) {
    kp_can_pose p{};
    if (kp_can_decode_pose(&f, base_, &p) != KP_CAN_OK) {
      ++stats_.malformed;
      return Kind::kMalformed;
    }
    if (count_ > 0) {
      const Stamped& last = ring_[(head_ + kHistory - 1) % kHistory];
      if (last.mc_time_ms == p.mc_time_ms) {
        ++stats_.duplicates;
        return Kind::kIgnored;
      }
      if (receive_us < last.t_us) receive_us = last.t_us;  // receive times never go backwards
    }
    ring_[head_] = {receive_us,
                    {static_cast<float>(p.x_mm), static_cast<float>(p.y_mm), p.heading_e4rad * 1e-4f},
                    p.mc_time_ms};
    head_ = (head_ + 1) % kHistory;
    if (count_ < kHistory) ++count_;
    ++stats_.poses;
    return Kind::kPose;
  }
  if (f.id == ((base_ + KP_CAN_COMMAND) & 0x7FFu)) {
    kp_can_command c{};
    if (kp_can_decode_command(&f, base_, &c) != KP_CAN_OK) {
      ++stats_.malformed;
      return Kind::kMalformed;
    }
    ++stats_.commands;
    switch (c.command) {
      case KP_CAN_CMD_DISABLE:
        enabled_ = false;
        break;
      case KP_CAN_CMD_ENABLE:
        enabled_ = true;
        break;
      case KP_CAN_CMD_RESET_COUNTERS:
        reset_requested_ = true;
        break;
      case KP_CAN_CMD_IDENTIFY:
        identify_until_us_ = receive_us + 1000000ll * (c.argument ? c.argument : 3);
        break;
      default:
        break;
    }
    return Kind::kCommand;
  }
  ++stats_.foreign;
  return Kind::kIgnored;
}

std::optional<Pose2D> CanInput::pose_at(std::int64_t capture_us) const {
  if (count_ == 0) return std::nullopt;
  auto at = [&](std::size_t k) -> const Stamped& {  // k = 0 oldest .. count_ - 1 newest
    return ring_[(head_ + kHistory - count_ + k) % kHistory];
  };
  const Stamped& newest = at(count_ - 1);
  if (capture_us >= newest.t_us) {
    if (capture_us - newest.t_us > cfg_.max_age_us || capture_us - newest.t_us > cfg_.max_extrapolation_us)
      return std::nullopt;
    return newest.pose;
  }
  if (capture_us <= at(0).t_us)
    return at(0).t_us - capture_us <= cfg_.max_age_us ? std::optional(at(0).pose) : std::nullopt;
  std::size_t k = count_ - 1;
  while (k > 0 && at(k - 1).t_us > capture_us) --k;
  const Stamped& a = at(k - 1);
  const Stamped& b = at(k);
  const double f = b.t_us == a.t_us
                       ? 1.0
                       : static_cast<double>(capture_us - a.t_us) / static_cast<double>(b.t_us - a.t_us);
  const double dh =
      std::remainder(static_cast<double>(b.pose.heading_rad - a.pose.heading_rad), 2.0 * std::numbers::pi);
  return Pose2D{static_cast<float>(a.pose.x_mm + f * (b.pose.x_mm - a.pose.x_mm)),
                static_cast<float>(a.pose.y_mm + f * (b.pose.y_mm - a.pose.y_mm)),
                static_cast<float>(a.pose.heading_rad + f * dh)};
}

}  // namespace kp
