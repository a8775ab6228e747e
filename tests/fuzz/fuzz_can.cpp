// libFuzzer target: CAN frames from the motion controller (POSE, COMMAND and anything else on the bus)
// through the C header's decoders and the firmware's CanInput; and the lines of a candump -L log.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "kinect_perception_can.h"
#include "kp/can_input.hpp"
#include "kp/can_log.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // frames: 2 bytes of id, 1 of dlc, 8 of data, 4 of receive time (ms)
  kp::CanInput in(KP_CAN_DEFAULT_BASE_ID, {});
  std::size_t k = 0;
  for (; k + 15 <= size; k += 15) {
    kp_can_frame f{};
    f.id = static_cast<std::uint32_t>(data[k] | (data[k + 1] << 8));
    f.dlc = data[k + 2];
    std::memcpy(f.data, data + k + 3, 8);
    std::uint32_t ms = 0;
    std::memcpy(&ms, data + k + 11, 4);
    kp_can_pose p;
    (void)kp_can_decode_pose(&f, KP_CAN_DEFAULT_BASE_ID, &p);
    kp_can_command c;
    (void)kp_can_decode_command(&f, KP_CAN_DEFAULT_BASE_ID, &c);
    kp_can_status s;
    (void)kp_can_decode_status(&f, KP_CAN_DEFAULT_BASE_ID, &s);
    kp_can_frame_header h;
    (void)kp_can_decode_frame_header(&f, KP_CAN_DEFAULT_BASE_ID, &h);
    (void)in.feed(f, static_cast<std::int64_t>(ms) * 1000);
    (void)in.pose_at(static_cast<std::int64_t>(ms) * 1000 + 20000);
  }
  // the rest as candump -L lines
  const std::string_view text(reinterpret_cast<const char*>(data) + k, size - k);
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos) nl = text.size();
    kp::CanLogEntry e;
    std::string error;
    (void)kp::parse_can_log_line(text.substr(pos, nl - pos), e, error);
    pos = nl + 1;
  }
  return 0;
}
