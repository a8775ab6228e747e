// candump -L log files: "(1436509052.249713) can0 123#DEADBEEF", written and read for bench runs.
#pragma once

#include <string>
#include <string_view>

#include "kinect_perception_can.h"
#include "kp/line_output.hpp"

namespace kp {

/// Appends frames to a candump -L log, one line each.
class CanLogWriter {
 public:
  CanLogWriter(LineSink& out, std::string interface_name) : out_(out), iface_(std::move(interface_name)) {}
  /// Writes one line; false if the output failed.
  bool write(const kp_can_frame& f, double time_s);

 private:
  LineSink& out_;
  std::string iface_;
};

/// One parsed log line.
struct CanLogEntry {
  double time_s = 0.0;  ///< seconds
  std::string interface_name;
  kp_can_frame frame{};
};

/// Parses a candump -L line (classic CAN, 11- or 29-bit ids); false with a message if it is malformed.
bool parse_can_log_line(std::string_view line, CanLogEntry& out, std::string& error);

}  // namespace kp
