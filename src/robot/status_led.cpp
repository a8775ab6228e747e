// The status LED's patterns.
#include "kp/status_led.hpp"

#include "kinect_perception_can.h"

namespace kp {

LedPattern led_pattern(std::uint8_t sensor, bool pose, bool error) {
  if (error || sensor == KP_CAN_SENSOR_STALLED) return LedPattern::kError;
  if (sensor != KP_CAN_SENSOR_OK) return LedPattern::kNoSensor;
  return pose ? LedPattern::kPose : LedPattern::kNoPose;
}

bool led_lit(LedPattern p, std::int64_t now_us) {
  const std::int64_t ms = (now_us / 1000) % 1000;
  switch (p) {
    case LedPattern::kNoSensor:
      return ms < 100;
    case LedPattern::kNoPose:
      return ms < 500;
    case LedPattern::kPose:
      return true;
    case LedPattern::kError:
      return ms % 200 < 100;
  }
  return false;
}

}  // namespace kp
