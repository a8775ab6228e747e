// The capture: a DepthDriver's frames into our own triple buffer, open with back-off, close and reopen when
// the device is gone or stalls; on its own thread, or inline in take().
#include "kp/freenect_source.hpp"

#include <pthread.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdlib>

namespace kp {

namespace {
constexpr std::uint32_t kFrameTicks = 2000000;  // 60 MHz ticks per 30 Hz frame
constexpr std::int64_t kEventsUs = 50000;       // one events call at most (stop() is seen this often)
constexpr std::int64_t kAccelPollUs = 33333;    // the accelerometer: 30 Hz, one sample per frame (live)
constexpr std::int64_t kAccelMaxAgeUs = 2 * kAccelPollUs;  // an older sample does not go with a frame
}  // namespace

bool FreenectSource::replaying_dump() {
  return std::getenv("FAKENECT_PATH") != nullptr;
}

FreenectSource::FreenectSource(SourceOptions o)
    : own_driver_(std::make_unique<FreenectDriver>()),
      driver_(*own_driver_),
      clock_(steady_clock()),
      opt_(o),
      watch_(kKinectFramePeriodUs, o.stall_reopen_us) {
  for (auto& b : buffers_) b.assign(kPixels, kRawNoReading);
}

FreenectSource::FreenectSource(DepthDriver& driver, Clock& clock, SourceOptions o)
    : driver_(driver), clock_(clock), opt_(o), watch_(kKinectFramePeriodUs, o.stall_reopen_us) {
  for (auto& b : buffers_) b.assign(kPixels, kRawNoReading);
}

FreenectSource::~FreenectSource() {
  stop();
}

void FreenectSource::start() {
  if (running_.exchange(true)) return;
  ended_flag_ = false;
  if (opt_.inline_capture) return;
  // the capture thread blocks every signal: SIGTERM and SIGINT go to the loop's thread, and no libusb call
  // here is interrupted (LIBUSB_ERROR_INTERRUPTED would look like an unplug)
  sigset_t all, old;
  sigfillset(&all);
  pthread_sigmask(SIG_BLOCK, &all, &old);
  thread_ = std::thread([this] { run(); });
  pthread_sigmask(SIG_SETMASK, &old, nullptr);
}

void FreenectSource::stop() {
  {
    // under the mutex the capture thread's wait for the processor holds: set between its test and its sleep,
    // the wake-up would be lost and join() would wait forever
    std::lock_guard<std::mutex> lock(mu_);
    running_.store(false);
  }
  taken_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (opt_.inline_capture) close_device();
}

bool FreenectSource::stop_within(std::int64_t timeout_us) {
  if (!thread_.joinable()) {
    stop();
    return true;
  }
  {
    std::unique_lock<std::mutex> lock(mu_);
    running_.store(false);
    taken_.notify_all();
    if (!ended_.wait_for(lock, std::chrono::microseconds(timeout_us), [this] { return ended_flag_; }))
      return false;
  }
  thread_.join();
  return true;
}

SourceStats FreenectSource::stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  return stats_;
}

bool FreenectSource::take(SourceFrame& out, std::int64_t deadline_us) {
  if (opt_.inline_capture) {  // one thread: the capture runs here until a frame, the end, or the deadline
    while (running_.load() && !pending() && phase_ != Phase::kEnded && clock_.now_us() < deadline_us)
      step(deadline_us);
  }
  std::unique_lock<std::mutex> lock(mu_);
  const auto wait_us = deadline_us - clock_.now_us();
  if (!opt_.inline_capture && !fresh_ && wait_us > 0) {
    cv_.wait_for(lock, std::chrono::microseconds(wait_us),
                 [this] { return fresh_ || state_.load() == SensorState::kEnd; });
  }
  if (!fresh_) return false;
  std::swap(reading_, ready_);
  fresh_ = false;
  out.raw = buffers_[reading_].data();
  out.device_timestamp = ready_ts_;
  out.arrival_us = ready_arrival_us_;
  out.skipped = pending_skips_;
  out.accel = ready_accel_;
  pending_skips_ = 0;
  if (opt_.dump)
    watch_.frame(clock_.now_us());  // the capture waited for this take: the next is owed from now
  taken_.notify_one();
  return true;
}

void FreenectSource::frame_callback(void* self, std::uint32_t timestamp) {
  static_cast<FreenectSource*>(self)->on_depth(timestamp);
}

void FreenectSource::on_depth(std::uint32_t timestamp) {
  const std::int64_t t = clock_.now_us();
  {
    std::unique_lock<std::mutex> lock(mu_);
    if (have_last_ts_ && timestamp == last_ts_) {  // the same exposure again: not a new frame
      ++stats_.duplicates;
      return;
    }
    // a frame after the stall time (inside one long events call: fakenect sleeps a dump's gaps there) still
    // ends in a reopen, as the silence would have without the frame
    if (watch_.reopen_due(t)) late_ = true;
    watch_.frame(t);
    if (held_) publish_held();  // no events call came between two frames (a dump without `a-` lines)
    // A dump is a bench run: every frame is processed, so the capture waits for the processor (here, on the
    // capture thread; fakenect then shortens its next pause). Live, the newest frame wins.
    if (opt_.dump && !opt_.inline_capture) taken_.wait(lock, [this] { return !fresh_ || !running_.load(); });
    ++stats_.frames;
    if (have_last_ts_) {  // gaps in the device clock are frames libfreenect dropped
      const std::uint32_t gap = timestamp - last_ts_;
      const std::uint32_t frames = (gap + kFrameTicks / 2) / kFrameTicks;
      if (frames > 1 && frames < 1000) stats_.dropped += frames - 1;
    }
    have_last_ts_ = true;
    last_ts_ = timestamp;
    if (fresh_) {
      ++pending_skips_;
      ++stats_.skipped;
    }
    std::swap(writing_, ready_);
    ready_ts_ = timestamp;
    ready_arrival_us_ = t;
    if (opt_.dump) {
      held_ = true;
      held_call_ = events_calls_;
    } else {
      fresh_ = true;
      ready_accel_.reset();
      if (accel_latest_ && t - accel_latest_us_ <= kAccelMaxAgeUs) ready_accel_ = accel_latest_;
    }
  }
  driver_.set_buffer(buffers_[writing_].data());
  cv_.notify_one();
}

// Opens the device; refused, it waits the back-off (doubling to 2 s), and a Kinect that is there but refuses
// twice gets a USB reset first.
void FreenectSource::try_open(std::int64_t now) {
  bool present = false;
  if (!driver_.open(buffers_[writing_].data(), &FreenectSource::frame_callback, this, present)) {
    driver_.close();
    state_.store(SensorState::kNoSensor);
    if (present && !opt_.dump && ++failed_opens_ >= 2) {  // there but refusing: reset it before the next try
      failed_opens_ = 0;
      spdlog::warn("Kinect present but not opening; USB reset: {}", driver_.reset_usb() ? "done" : "failed");
    }
    spdlog::warn("no Kinect; retrying in {} ms", backoff_ms_);
    retry_at_us_ = now + std::int64_t{backoff_ms_} * 1000;
    backoff_ms_ = std::min(backoff_ms_ * 2, 2000);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (state_.load() == SensorState::kNoSensor && stats_.frames > 0) ++stats_.reopens;
    have_last_ts_ = false;  // a new device (or a reset one) has its own clock: no gap against the old one
    late_ = false;
  }
  watch_.opened(now);
  state_.store(SensorState::kOk);
  backoff_ms_ = 100;
  failed_opens_ = 0;
  phase_ = Phase::kOpen;
  next_accel_us_ = now;
  blinking_ = false;
  driver_.led(false);
  if (!opt_.dump && !driver_.has_accel() && !said_no_accel_) {
    spdlog::info(
        "no accelerometer (no motor device 045e:02b0: a Kinect 1473 or for Windows): the floor fit carries "
        "the pitch");
    said_no_accel_ = true;
  }
}

// After an events call: the device gone (libfreenect's dead device, or the end of a dump), a stall
// (libfreenect 0.5.3 marks a transfer dead when a resubmit fails with anything but NO_DEVICE; its events then
// return 0 and no frame comes), or the accelerometer's reading and poll.
void FreenectSource::after_events(int result, std::int64_t now) {
  if (held_ && (result < 0 || events_calls_ > held_call_)) {  // (held_: the capture's own, as is poll)
    poll_accel(now);  // fakenect's state: the `a-` line after the frame's (no USB transfer)
    std::lock_guard<std::mutex> lock(mu_);
    publish_held();
  }
  if (result < 0) {
    close_device();
    if (opt_.dump) {
      phase_ = Phase::kEnded;
      state_.store(SensorState::kEnd);
      cv_.notify_all();
      return;
    }
    state_.store(SensorState::kNoSensor);
    spdlog::warn("Kinect lost; reopening");
    retry_at_us_ = now;
    return;
  }
  bool late = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    std::swap(late, late_);
  }
  if (late || watch_.reopen_due(now)) {  // reopen right away (a dump's replay goes on where it stopped)
    spdlog::warn("no frame for {} ms or more with the Kinect open: closing and reopening it",
                 opt_.stall_reopen_us / 1000);
    {
      std::lock_guard<std::mutex> lock(mu_);
      ++stats_.stall_reopens;
    }
    close_device();
    state_.store(SensorState::kNoSensor);
    retry_at_us_ = now;
    return;
  }
  if (!opt_.dump) poll_accel(now);
}

// The held frame of a dump goes out with the accelerometer's last reading (under mu_).
void FreenectSource::publish_held() {
  held_ = false;
  fresh_ = true;
  ready_accel_ = accel_latest_;
  cv_.notify_one();
}

// One step of the capture: an open try once the back-off is over, or one events call of at most 50 ms
// (ending by until_us when inline).
void FreenectSource::step(std::int64_t until_us) {
  const std::int64_t now = clock_.now_us();
  if (phase_ == Phase::kClosed) {
    if (now < retry_at_us_) {
      clock_.sleep_until(std::min(retry_at_us_, until_us));
      return;
    }
    try_open(now);
    return;
  }
  if (phase_ != Phase::kOpen) return;
  ++events_calls_;
  const int r = driver_.events(std::clamp<std::int64_t>(until_us - now, 1, kEventsUs));
  after_events(r, clock_.now_us());
}

void FreenectSource::close_device() {
  if (phase_ != Phase::kOpen) return;
  if (!opt_.dump) {  // a reopened device counts from zero: what this one did is kept
    note_accel_transfers();
    std::lock_guard<std::mutex> lock(mu_);
    accel_readings_base_ = stats_.accel_readings;
    accel_timeouts_base_ = stats_.accel_timeouts;
    accel_failures_base_ = stats_.accel_failures;
  }
  driver_.close();
  phase_ = Phase::kClosed;
}

// The accelerometer's reading (live: completed in the events call just made), its next poll, and the LED for
// IDENTIFY. The poll is a transfer started here and answered in a later events call: the capture never waits
// for it, and one the device leaves unanswered times out (KinectMotor::kTimeoutMs).
void FreenectSource::poll_accel(std::int64_t t) {
  AccelReading a;
  const bool got = driver_.accel(a);
  if (got) {
    std::lock_guard<std::mutex> lock(mu_);
    if (a.zero && !stats_.accel_zero)
      spdlog::info(
          "the accelerometer reads zero (Kinect 1473 or for Windows without its audio firmware): the floor "
          "fit carries the pitch");
    stats_.accel_zero = a.zero;
    accel_latest_ = a.g;  // (zeros too: the pipeline says so and aims by the floor alone)
    accel_latest_us_ = t;
  }
  const bool want_blink = identify_until_us_.load() > t;
  if (want_blink != blinking_) {
    driver_.led(want_blink);
    blinking_ = want_blink;
  }
  if (opt_.dump) return;
  if (t >= next_accel_us_) {
    next_accel_us_ += kAccelPollUs;
    if (next_accel_us_ <= t) next_accel_us_ = t + kAccelPollUs;  // (after a long events call: no burst)
    driver_.request_accel();
    note_accel_transfers();
  } else if (got) {
    note_accel_transfers();
  }
}

// The motor's transfer counts into the stats, and a timeout or a failure said when it first happens.
void FreenectSource::note_accel_transfers() {
  const MotorCounters c = driver_.accel_counters();
  std::lock_guard<std::mutex> lock(mu_);
  if (c.timeouts > stats_.accel_timeouts && stats_.accel_timeouts == 0)
    spdlog::warn("the accelerometer did not answer within {} ms; frames go on without its reading",
                 KinectMotor::kTimeoutMs);
  if (c.failures > stats_.accel_failures && stats_.accel_failures == 0)
    spdlog::warn("an accelerometer transfer failed; frames go on without its reading");
  stats_.accel_readings = accel_readings_base_ + c.readings;
  stats_.accel_timeouts = accel_timeouts_base_ + c.timeouts;
  stats_.accel_failures = accel_failures_base_ + c.failures;
}

void FreenectSource::run() {
  apply_thread_settings(opt_.capture, "capture thread");
  while (running_.load() && phase_ != Phase::kEnded) step(clock_.now_us() + kEventsUs);
  close_device();
  std::lock_guard<std::mutex> lock(mu_);
  running_.store(false);
  ended_flag_ = true;
  ended_.notify_all();
}

}  // namespace kp
