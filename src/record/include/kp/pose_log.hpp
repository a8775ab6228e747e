// Robot poses from a CSV log (device_timestamp,x_mm,y_mm,heading_deg), interpolated to frame times.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "kp/types.hpp"

namespace kp {

/// Unwraps the Kinect's 32-bit 60 MHz timestamp into a monotonic 64-bit count.
class TimestampUnwrapper {
 public:
  std::int64_t unwrap(std::uint32_t ts);

 private:
  bool have_ = false;
  std::uint32_t last_ = 0;
  std::int64_t base_ = 0;
};

/// A pose log; entries must be in time order.
class PoseLog {
 public:
  struct Sample {
    std::int64_t t = 0;  ///< unwrapped device timestamp (60 MHz ticks)
    Pose2D pose;
  };

  /// Parses the CSV; a first line that does not start with a digit is a header; '#' lines are comments.
  bool load(const std::string& path, std::string& error);
  bool parse(const std::string& text, const std::string& source, std::string& error);

  /// Linear interpolation (heading along the shorter arc); held constant beyond the ends.
  std::optional<Pose2D> at(std::int64_t t) const;

  const std::vector<Sample>& samples() const { return samples_; }

 private:
  std::vector<Sample> samples_;
};

/// Parses "X_MM,Y_MM,HEADING_DEG"; false if malformed or out of range.
bool parse_pose_arg(const std::string& s, Pose2D& out, std::string& error);

}  // namespace kp
