// Depth source on libfreenect's async API (live Kinect, or fakenect replaying a dump through the same API).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "kp/clock.hpp"
#include "kp/depth_driver.hpp"
#include "kp/realtime.hpp"
#include "kp/stall_watch.hpp"
#include "kp/types.hpp"

namespace kp {

/// A USB device of a Kinect v1 that libfreenect 0.5.3 drives (vendor 045e, Microsoft).
struct KinectUsbId {
  std::uint16_t product;  ///< USB product id
  const char* part;       ///< "camera", "motor" or "audio"
  const char* model;      ///< which Kinects have it
};

/// Every Kinect v1 device libfreenect knows (freenect_internal.h): the Xbox 360 Kinect (model 1414, and model
/// 1473, whose camera has the same id and whose motor answers through the audio device) and the Kinect for
/// Windows. The udev rules (board/common/60-kinect-perception.rules) list them all.
inline constexpr KinectUsbId kKinectUsbIds[] = {
    {0x02ae, "camera", "Xbox 360 Kinect 1414 and 1473"},
    {0x02bf, "camera", "Kinect for Windows"},
    {0x02b0, "motor", "Xbox 360 Kinect 1414"},
    {0x02c2, "motor", "Kinect for Windows"},
    {0x02ad, "audio", "Xbox 360 Kinect 1414 and 1473"},
    {0x02be, "audio", "Kinect for Windows, 1473 (as it starts)"},
    {0x02c3, "audio", "Kinect for Windows, 1473 (the SDK's firmware)"},
    {0x02bb, "audio", "Kinect for Windows, 1473 (the beta SDK's firmware)"},
};

/// What the capture side is doing.
enum class SensorState : std::uint8_t {
  kOk = 0,        ///< streaming
  kNoSensor = 1,  ///< no Kinect (unplugged, dead, busy): reopening with back-off
  kStalled = 2,   ///< open, but frames stopped
  kEnd = 3,       ///< fakenect reached the end of its dump
  kStopped = 4,   ///< the firmware is stopping (the last STATUS; protocol version 2)
};

/// One delivered frame (points into the source's buffers until the next take()).
struct SourceFrame {
  const std::uint16_t* raw = nullptr;  ///< 640 x 480 raw 11-bit disparity
  std::uint32_t device_timestamp = 0;  ///< Kinect timestamp (60 MHz ticks)
  std::int64_t arrival_us = 0;         ///< steady clock when the frame arrived (us)
  std::uint32_t skipped = 0;           ///< frames that arrived since the last take() and were overwritten
  std::optional<AccelG> accel;         ///< the accelerometer sample taken with the frame, if any (g)
};

/// Counters of the capture side.
struct SourceStats {
  std::uint64_t frames = 0;         ///< frames delivered by libfreenect
  std::uint64_t skipped = 0;        ///< overwritten before processing (processing fell behind)
  std::uint64_t dropped = 0;        ///< missing frames seen as device-timestamp gaps
  std::uint64_t reopens = 0;        ///< successful reopen after loss of the device
  std::uint64_t stall_reopens = 0;  ///< closed and reopened because no frame came for the stall time
  std::uint64_t duplicates = 0;     ///< frames with the previous one's device timestamp, not passed on
  bool accel_zero = false;  ///< accelerometer reads all zeros (1473 / Kinect for Windows without firmware)
  std::uint64_t accel_readings = 0;  ///< live accelerometer readings (the motor's control transfers)
  std::uint64_t accel_timeouts = 0;  ///< live accelerometer transfers the device did not answer in time
  std::uint64_t accel_failures = 0;  ///< live accelerometer transfers that failed otherwise
};

/// The Kinect's frame period: 30 Hz (us).
inline constexpr std::int64_t kKinectFramePeriodUs = 33333;

/// How the capture runs.
struct SourceOptions {
  std::int64_t stall_reopen_us = 1000000;  ///< open, and no frame for this long: closed and opened again (us)
  ThreadSettings capture{};  ///< the capture thread's own scheduling (it does not take the loop's)
  bool dump =
      false;  ///< replaying a dump: every frame is taken, and the end of events is the end of the dump
  /// No capture thread: take() runs the capture itself until a frame comes or its deadline passes. With a
  /// scripted driver on a virtual clock that is the fault tests' deterministic single-threaded loop.
  bool inline_capture = false;
};

/// Captures from a DepthDriver (libfreenect) on its own thread, which makes every driver call; the newest
/// frame wins. The capture: open with back-off while there is no Kinect, stream, close and reopen when the
/// device is gone or stops delivering.
class FreenectSource {
 public:
  /// libfreenect (or fakenect) on the steady clock.
  explicit FreenectSource(SourceOptions o = {});
  /// Any driver and clock (both must outlive the source).
  FreenectSource(DepthDriver& driver, Clock& clock, SourceOptions o);
  ~FreenectSource();
  FreenectSource(const FreenectSource&) = delete;
  FreenectSource& operator=(const FreenectSource&) = delete;

  /// Starts the capture thread (it opens the device, with back-off while there is none).
  void start();
  /// Stops and joins the capture thread.
  void stop();
  /// Stops the capture thread and joins it if it ends within timeout_us; false if it did not (a libfreenect
  /// call that does not return: the caller then exits without the join).
  bool stop_within(std::int64_t timeout_us);

  /// Waits until a new frame arrives or until deadline_us (the clock's); true with the frame if one did.
  bool take(SourceFrame& out, std::int64_t deadline_us);

  /// What the capture last set (ok, no sensor, end).
  SensorState state() const { return state_.load(); }
  /// What STATUS reports at now (the clock's, us): state(), or stalled when the device is open and no frame
  /// came for two frame periods.
  SensorState state_at(std::int64_t now) const {
    const SensorState s = state_.load();
    return s == SensorState::kOk && watch_.stalled(now) ? SensorState::kStalled : s;
  }
  /// True if a frame is waiting to be taken.
  bool pending() const {
    std::lock_guard<std::mutex> lock(mu_);
    return fresh_;
  }
  SourceStats stats() const;
  /// Sets the LED to blinking green until the given time (us), e.g. for IDENTIFY.
  void identify_until(std::int64_t until_us) { identify_until_us_.store(until_us); }

  /// True when FAKENECT_PATH is set: the end of events is the end of a dump, not an unplug.
  static bool replaying_dump();

 private:
  enum class Phase { kClosed, kOpen, kEnded };
  void run();
  void step(std::int64_t until_us);
  void try_open(std::int64_t now);
  void after_events(int result, std::int64_t now);
  void close_device();
  void poll_accel(std::int64_t t);
  void note_accel_transfers();
  void publish_held();
  static void frame_callback(void* self, std::uint32_t timestamp);
  void on_depth(std::uint32_t timestamp);

  std::unique_ptr<DepthDriver> own_driver_;
  DepthDriver& driver_;
  Clock& clock_;
  SourceOptions opt_;
  std::vector<std::uint16_t> buffers_[3];
  int writing_ = 0, ready_ = 1, reading_ = 2;  ///< the driver's, the newest complete, the processor's
  bool fresh_ = false;
  std::uint32_t ready_ts_ = 0;
  std::int64_t ready_arrival_us_ = 0;
  std::optional<AccelG> ready_accel_;  ///< the ready frame's accelerometer sample
  // Replaying a dump, a frame is held until the events call after its own has read the `a-` line that
  // follows its `d-` line (fakenect reads one line per call), then published with that sample.
  bool held_ = false;
  std::uint64_t events_calls_ = 0;      ///< events calls made (the capture's)
  std::uint64_t held_call_ = 0;         ///< the call that delivered the held frame
  std::optional<AccelG> accel_latest_;  ///< the last accelerometer reading (under mu_)
  std::int64_t accel_latest_us_ = 0;    ///< when it was read (clock, us)
  std::uint32_t pending_skips_ = 0;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::condition_variable taken_;  ///< replaying a dump: the capture waits until the last frame was taken
  std::condition_variable ended_;  ///< the capture thread is done (ended_flag_)
  bool ended_flag_ = false;
  std::thread thread_;
  std::atomic<bool> running_{false};
  std::atomic<SensorState> state_{SensorState::kNoSensor};
  std::atomic<std::int64_t> identify_until_us_{0};
  SourceStats stats_;
  StallWatch watch_;
  bool late_ = false;  ///< a frame came after the stall time (under mu_)
  bool have_last_ts_ = false;
  std::uint32_t last_ts_ = 0;
  // the capture's own state (its thread, or take()'s caller inline)
  Phase phase_ = Phase::kClosed;
  std::int64_t retry_at_us_ = 0;    ///< the next open try (clock, us)
  std::int64_t next_accel_us_ = 0;  ///< the next accelerometer poll (clock, us)
  int backoff_ms_ = 100;            ///< the wait after the next failed open (ms; doubles to 2 s)
  int failed_opens_ = 0;            ///< opens refused by a Kinect that is there (two: a USB reset)
  bool blinking_ = false;
  bool said_no_accel_ = false;  ///< "no accelerometer" was logged
  // the accelerometer counts of the devices closed before (a reopened motor counts from zero)
  std::uint64_t accel_readings_base_ = 0, accel_timeouts_base_ = 0, accel_failures_base_ = 0;
};

}  // namespace kp
