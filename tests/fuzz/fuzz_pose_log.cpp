// libFuzzer target: a pose log (CSV device_timestamp,x_mm,y_mm,heading_deg) and a --pose argument.
#include <cstddef>
#include <cstdint>
#include <string>

#include "kp/pose_log.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  kp::PoseLog log;
  std::string error;
  (void)log.parse(text, "fuzz.csv", error);
  kp::Pose2D pose;
  (void)kp::parse_pose_arg(text.substr(0, 64), pose, error);
  return 0;
}
