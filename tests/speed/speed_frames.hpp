// The fixed frames of the speed benchmark and the reference-equivalence test: simulated scenes and real
// dumps.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "kp/config.hpp"
#include "kp/types.hpp"

namespace kp {

/// One raw frame with the configuration and pose the firmware would process it with.
struct SpeedFrame {
  std::string name;                ///< "sim-..." rendered here, "real-..." read from a dump
  Config cfg;                      ///< configuration of the frame's mount and device
  std::vector<std::uint16_t> raw;  ///< 640 x 480 raw 11-bit values
  std::optional<Pose2D> pose;      ///< reported robot pose (field frame), if any
};

/// The names of the frames, in order.
std::vector<std::string> speed_frame_names();

/// Renders the simulated frames (all sensor effects on) and reads the real ones from real_dir using the
/// configs in config_dir; only those named in only (comma-separated) unless it is empty. Throws
/// std::runtime_error naming what could not be read.
std::vector<SpeedFrame> speed_frames(const std::string& real_dir, const std::string& config_dir,
                                     const std::string& only = "");

}  // namespace kp
