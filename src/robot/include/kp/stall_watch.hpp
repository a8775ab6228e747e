// Whether a Kinect that is open still delivers frames: "stalled" after two frame periods without one, and a
// reopen due after the configured stall time (libfreenect's transfers can die with the device still open).
#pragma once

#include <atomic>
#include <cstdint>

namespace kp {

/// Times are a steady clock in us, passed in (the tests inject them). frame() and opened() are called on the
/// capture thread, stalled() also on the loop's.
class StallWatch {
 public:
  /// frame_period_us: the sensor's frame period (us); reopen_after_us: the silence after which the device is
  /// closed and opened again (us).
  StallWatch(std::int64_t frame_period_us, std::int64_t reopen_after_us)
      : period_us_(frame_period_us), reopen_after_us_(reopen_after_us) {}

  /// A device was (re)opened at now: it owes its first frame from then on.
  void opened(std::int64_t now) { since_us_.store(now); }
  /// A frame arrived at now; or (replaying a dump, where the capture waits for the processor) the processor
  /// took one at now: the next is owed from then on.
  void frame(std::int64_t now) { since_us_.store(now); }

  /// How long the owed frame is late (us; 0 before it is a period late).
  std::int64_t silent_us(std::int64_t now) const {
    const std::int64_t s = now - since_us_.load();
    return s > period_us_ ? s : 0;
  }
  /// No frame for more than two periods (STATUS: stalled).
  bool stalled(std::int64_t now) const { return now - since_us_.load() > 2 * period_us_; }
  /// No frame for the stall time: close the device and open it again.
  bool reopen_due(std::int64_t now) const { return now - since_us_.load() >= reopen_after_us_; }

 private:
  std::int64_t period_us_, reopen_after_us_;
  std::atomic<std::int64_t> since_us_{0};
};

}  // namespace kp
