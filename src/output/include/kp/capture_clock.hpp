// The exposure time of each depth frame on the host's steady clock, from the Kinect's own timestamps.
#pragma once

#include <array>
#include <cstdint>

namespace kp {

/// A frame arrives on the host after its exposure, readout and USB transfer: exposure = arrival - that time.
/// The arrival time itself jitters (USB scheduling, the capture thread's wake-up; jitter only ever adds
/// delay), so the Kinect's 60 MHz timestamps, which space frames exactly, are put on the host clock by the
/// least arrival delay seen over the last kWindow frames (that also follows the drift between the two
/// clocks). A jump of more than kResyncUs against that estimate (a reopened device, a new clock) starts
/// again. No allocation.
class CaptureClock {
 public:
  static constexpr int kWindow = 64;                 ///< frames (2.1 s at 30 Hz)
  static constexpr std::int64_t kResyncUs = 500000;  ///< (us)

  /// exposure_to_arrival_us: from the exposure to the frame's arrival (run.exposure_to_arrival_ms).
  explicit CaptureClock(std::int64_t exposure_to_arrival_us) : lag_us_(exposure_to_arrival_us) {}

  /// The exposure time (host steady clock, us) of the frame with this device timestamp (60 MHz ticks,
  /// wrapping) that arrived at arrival_us (host steady clock, us).
  std::int64_t exposure_us(std::uint32_t device_timestamp, std::int64_t arrival_us);

 private:
  std::int64_t lag_us_;
  bool have_ = false;
  std::uint32_t last_ts_ = 0;
  std::int64_t ticks_ = 0;                       ///< unwrapped device clock (60 MHz ticks)
  std::array<std::int64_t, kWindow> offsets_{};  ///< arrival - device time of recent frames (us)
  int count_ = 0, next_ = 0;
};

}  // namespace kp
