// What the motion controller sends: poses (stamped on receipt, interpolated to capture times) and commands.
#pragma once

#include <array>
#include <cstdint>
#include <optional>

#include "kinect_perception_can.h"
#include "kp/types.hpp"

namespace kp {

/// Pose handling parameters.
struct PoseInputConfig {
  std::int64_t max_age_us = 300000;  ///< a pose older than this at capture time is stale: none is used
  std::int64_t max_extrapolation_us = 60000;  ///< beyond the newest pose, hold it at most this long
};

/// Counters of the input side.
struct CanInputStats {
  std::uint32_t poses = 0;       ///< poses accepted
  std::uint32_t duplicates = 0;  ///< poses repeating the previous mc_time (ignored)
  std::uint32_t commands = 0;    ///< commands accepted
  std::uint32_t malformed = 0;   ///< frames with our ids that failed to decode (wrong length, values)
  std::uint32_t foreign = 0;     ///< frames with other ids (ignored)
};

/// Decodes incoming frames; keeps a short pose history. Fixed size, no allocation.
class CanInput {
 public:
  CanInput(std::uint32_t base_id, const PoseInputConfig& cfg) : base_(base_id & 0x7FFu), cfg_(cfg) {}

  enum class Kind { kPose, kCommand, kIgnored, kMalformed };

  /// Feeds one received frame with its receive time on the firmware's clock (us).
  Kind feed(const kp_can_frame& f, std::int64_t receive_us);

  /// The pose at a capture time: interpolated between the poses around it (heading along the shorter arc),
  /// held beyond the newest for max_extrapolation_us, none when stale or absent.
  std::optional<Pose2D> pose_at(std::int64_t capture_us) const;

  bool enabled() const { return enabled_; }
  /// True once after a RESET_COUNTERS command.
  bool take_reset_request() {
    const bool r = reset_requested_;
    reset_requested_ = false;
    return r;
  }
  /// Until when (us) the LED should blink after IDENTIFY.
  std::int64_t identify_until_us() const { return identify_until_us_; }
  const CanInputStats& stats() const { return stats_; }
  void reset_stats() { stats_ = {}; }

 private:
  struct Stamped {
    std::int64_t t_us;
    Pose2D pose;
    std::uint16_t mc_time_ms;
  };
  static constexpr std::size_t kHistory = 32;
  std::uint32_t base_;
  PoseInputConfig cfg_;
  std::array<Stamped, kHistory> ring_{};
  std::size_t count_ = 0;  ///< valid entries
  std::size_t head_ = 0;   ///< next write position
  bool enabled_ = true;
  bool reset_requested_ = false;
  std::int64_t identify_until_us_ = 0;
  CanInputStats stats_;
};

}  // namespace kp
