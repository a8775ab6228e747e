// The status LED's patterns: what the firmware is doing, readable from across the pit.
#pragma once

#include <cstdint>

namespace kp {

/// What the LED shows.
enum class LedPattern : std::uint8_t {
  kNoSensor,  ///< a 100 ms flash every second: no Kinect (or the end of a dump)
  kNoPose,    ///< 1 Hz, half on: running, no pose from the motion controller
  kPose,      ///< steady on: running with a pose
  kError,     ///< 5 Hz: a stalled Kinect, a CAN bus error in the last 2 s, or a GPIO error
};

/// The pattern for a STATUS's sensor state (KP_CAN_SENSOR_*), whether a pose was used, and an error.
LedPattern led_pattern(std::uint8_t sensor, bool pose, bool error);
/// Whether the LED is lit at now (us) in pattern p.
bool led_lit(LedPattern p, std::int64_t now_us);

}  // namespace kp
