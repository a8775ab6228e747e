// libfreenect capture: async API on one thread, 11-bit depth into our own triple buffer, reopen with
// back-off.
#include "kp/freenect_source.hpp"

#include <dlfcn.h>
#include <fmt/format.h>
#include <libfreenect.h>
#include <libusb.h>
#include <pthread.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <numbers>
#include <string_view>

namespace kp {

namespace {

// freenect_update_tilt_state is missing from fakenect: looked up at run time so the binary loads under both.
using UpdateTiltFn = int (*)(freenect_device*);
UpdateTiltFn update_tilt_fn() {
  static const auto fn = reinterpret_cast<UpdateTiltFn>(dlsym(RTLD_DEFAULT, "freenect_update_tilt_state"));
  return fn;
}

constexpr std::uint32_t kFrameTicks = 2000000;  // 60 MHz ticks per 30 Hz frame

// After a crash the camera can answer LIBUSB_ERROR_BUSY until it is reset: a USB port reset of every Kinect
// camera present (kKinectUsbIds).
bool reset_kinect_camera() {
  libusb_context* ctx = nullptr;
  if (libusb_init(&ctx) != 0) return false;
  bool done = false;
  for (const KinectUsbId& id : kKinectUsbIds) {
    if (std::string_view(id.part) != "camera") continue;
    if (libusb_device_handle* h = libusb_open_device_with_vid_pid(ctx, 0x045e, id.product)) {
      done = libusb_reset_device(h) == 0 || done;
      libusb_close(h);
    }
  }
  libusb_exit(ctx);
  return done;
}

}  // namespace

std::int64_t FreenectSource::now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

bool FreenectSource::replaying_dump() {
  return std::getenv("FAKENECT_PATH") != nullptr;
}

FreenectSource::FreenectSource(std::int64_t stall_reopen_us, ThreadSettings capture)
    : watch_(kKinectFramePeriodUs, stall_reopen_us), stall_reopen_us_(stall_reopen_us), capture_(capture) {
  for (auto& b : buffers_) b.assign(kPixels, kRawNoReading);
}

FreenectSource::~FreenectSource() {
  stop();
}

void FreenectSource::start() {
  if (running_.exchange(true)) return;
  replay_ = replaying_dump();
  ended_flag_ = false;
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
}

bool FreenectSource::stop_within(std::int64_t timeout_us) {
  if (!thread_.joinable()) return true;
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
  std::unique_lock<std::mutex> lock(mu_);
  const auto wait_us = deadline_us - now_us();
  if (!fresh_ && wait_us > 0) {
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
  pending_skips_ = 0;
  if (replay_) watch_.frame(now_us());  // the capture waited for this take: the next frame is owed from now
  taken_.notify_one();
  return true;
}

void FreenectSource::on_depth(void* /*buffer*/, std::uint32_t timestamp) {
  const std::int64_t t = now_us();
  {
    std::unique_lock<std::mutex> lock(mu_);
    // A dump is a bench run: every frame is processed, so the capture waits for the processor (here, on the
    // capture thread; fakenect then shortens its next pause). Live, the newest frame wins.
    // a frame after the stall time (inside one long events call: fakenect sleeps a dump's gaps there) still
    // ends in a reopen, as the silence would have without the frame
    if (watch_.reopen_due(t)) late_ = true;
    watch_.frame(t);
    if (replay_) taken_.wait(lock, [this] { return !fresh_ || !running_.load(); });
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
    fresh_ = true;
    ready_ts_ = timestamp;
    ready_arrival_us_ = t;
  }
  freenect_set_depth_buffer(static_cast<freenect_device*>(dev_), buffers_[writing_].data());
  cv_.notify_one();
}

// Opens the first Kinect and starts its depth stream (11-bit, 640 x 480); false if there is none or it
// refuses (ctx and dev are then what was opened, for close_after_failure).
bool FreenectSource::open(void*& ctx_out, void*& dev_out) {
  freenect_context* ctx = nullptr;
  freenect_device* dev = nullptr;
  bool opened = false;
  if (freenect_init(&ctx, nullptr) >= 0) {
    freenect_set_log_level(ctx, FREENECT_LOG_ERROR);
    freenect_select_subdevices(
        ctx, static_cast<freenect_device_flags>(FREENECT_DEVICE_MOTOR | FREENECT_DEVICE_CAMERA));
    if (freenect_num_devices(ctx) > 0 && freenect_open_device(ctx, &dev, 0) >= 0) {
      dev_ = dev;
      freenect_set_user(dev, this);
      freenect_set_depth_callback(dev, [](freenect_device* d, void* buf, std::uint32_t ts) {
        static_cast<FreenectSource*>(freenect_get_user(d))->on_depth(buf, ts);
      });
      const freenect_frame_mode mode =
          freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_11BIT);
      opened = mode.is_valid && freenect_set_depth_mode(dev, mode) >= 0 &&
               freenect_set_depth_buffer(dev, buffers_[writing_].data()) >= 0 &&
               freenect_start_depth(dev) >= 0;
    }
  }
  ctx_out = ctx;
  dev_out = dev;
  return opened;
}

// After a failed open: closes what was opened and waits the back-off (doubling to 2 s); a Kinect that is
// there but refuses twice gets a USB reset first.
void FreenectSource::close_after_failure(void* ctx_p, void* dev_p, bool dump, int& backoff_ms,
                                         int& failed_opens) {
  auto* ctx = static_cast<freenect_context*>(ctx_p);
  const bool present = ctx && freenect_num_devices(ctx) > 0;
  if (dev_p) freenect_close_device(static_cast<freenect_device*>(dev_p));
  if (ctx) freenect_shutdown(ctx);
  dev_ = nullptr;
  state_.store(SensorState::kNoSensor);
  if (present && !dump && ++failed_opens >= 2) {  // there but refusing: reset it before the next try
    failed_opens = 0;
    spdlog::warn("Kinect present but not opening; USB reset: {}", reset_kinect_camera() ? "done" : "failed");
  }
  spdlog::warn("no Kinect; retrying in {} ms", backoff_ms);
  for (int waited = 0; waited < backoff_ms && running_.load(); waited += 20)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  backoff_ms = std::min(backoff_ms * 2, 2000);
}

// The accelerometer's pitch (a blocking control transfer: polled slowly), and the LED for IDENTIFY.
void FreenectSource::poll_accel(void* dev_p, bool dump, std::int64_t t, bool& blinking) {
  auto* dev = static_cast<freenect_device*>(dev_p);
  const UpdateTiltFn fn = update_tilt_fn();
  const bool updated = fn && fn(dev) >= 0;
  freenect_raw_tilt_state* s = freenect_get_tilt_state(dev);
  if (s && (updated || dump)) {  // fakenect has no update: its state follows the dump's a-*.dump files
    double ax = 0, ay = 0, az = 0;
    freenect_get_mks_accel(s, &ax, &ay, &az);
    std::lock_guard<std::mutex> lock(mu_);
    const bool zero = s->accelerometer_x == 0 && s->accelerometer_y == 0 && s->accelerometer_z == 0;
    if (zero && !stats_.accel_zero && updated)
      spdlog::info(
          "the accelerometer reads zero (Kinect 1473 or for Windows without its audio firmware): the floor "
          "fit carries the pitch");
    stats_.accel_zero = zero;
    stats_.accel_valid = !stats_.accel_zero;
    if (stats_.accel_valid)
      stats_.accel_pitch_deg = static_cast<float>(std::atan2(az, -ay) * 180.0 / std::numbers::pi);
  }
  const bool want_blink = identify_until_us_.load() > t;
  if (want_blink != blinking) {
    freenect_set_led(dev, want_blink ? LED_BLINK_GREEN : LED_GREEN);
    blinking = want_blink;
  }
}

// Processes libfreenect's events until the stream ends (end of a dump, or the device is gone), no frame
// came for the stall time (libfreenect 0.5.3 marks a transfer dead when a resubmit fails with anything but
// NO_DEVICE; its events then return 0 and no frame comes), or stop(). True if it ended on a stall.
bool FreenectSource::stream(void* ctx, void* dev) {
  const bool dump = replaying_dump();
  freenect_set_led(static_cast<freenect_device*>(dev), LED_GREEN);
  std::int64_t next_accel = 0;
  bool blinking = false, stalled = false;
  while (running_.load()) {
    timeval tv{0, 50000};
    if (freenect_process_events_timeout(static_cast<freenect_context*>(ctx), &tv) < 0) break;
    const std::int64_t t = now_us();
    bool late = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      std::swap(late, late_);
    }
    if (late || watch_.reopen_due(t)) {
      spdlog::warn("no frame for {} ms or more with the Kinect open: closing and reopening it",
                   stall_reopen_us_ / 1000);
      std::lock_guard<std::mutex> lock(mu_);
      ++stats_.stall_reopens;
      stalled = true;
      break;
    }
    if (t < next_accel) continue;
    next_accel = t + 500000;
    poll_accel(dev, dump, t, blinking);
  }
  freenect_stop_depth(static_cast<freenect_device*>(dev));
  freenect_close_device(static_cast<freenect_device*>(dev));
  freenect_shutdown(static_cast<freenect_context*>(ctx));
  dev_ = nullptr;
  return stalled;
}

void FreenectSource::run() {
  apply_thread_settings(capture_, "capture thread");
  const bool dump = replaying_dump();
  int backoff_ms = 100;
  int failed_opens = 0;
  while (running_.load()) {
    void* ctx = nullptr;
    void* dev = nullptr;
    if (!open(ctx, dev)) {
      close_after_failure(ctx, dev, dump, backoff_ms, failed_opens);
      continue;
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (state_.load() == SensorState::kNoSensor && stats_.frames > 0) ++stats_.reopens;
      have_last_ts_ = false;  // a new device (or a reset one) has its own clock: no gap against the old one
    }
    watch_.opened(now_us());
    state_.store(SensorState::kOk);
    backoff_ms = 100;
    failed_opens = 0;
    if (stream(ctx, dev)) {  // a stall: reopen right away (a dump's replay goes on where it stopped)
      state_.store(SensorState::kNoSensor);
      continue;
    }
    if (dump) {
      state_.store(SensorState::kEnd);
      cv_.notify_all();
      break;
    }
    if (running_.load()) {
      state_.store(SensorState::kNoSensor);
      spdlog::warn("Kinect lost; reopening");
    }
  }
  std::lock_guard<std::mutex> lock(mu_);
  running_.store(false);
  ended_flag_ = true;
  ended_.notify_all();
}

}  // namespace kp
