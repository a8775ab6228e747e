// Fault injection: the robot's loop, source and paced CAN queue on a virtual clock, with a scripted Kinect
// behind the driver interface and a scripted bus behind the transport interface. Each case asserts on
// counters, on the STATUS messages sent and on the virtual clock, never on wall time.
#include <gtest/gtest.h>
#include <libusb.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "kinect_perception_can.h"
#include "kp/can_bus_sink.hpp"
#include "kp/dump_reader.hpp"
#include "kp/dump_recorder.hpp"
#include "kp/live_loop.hpp"
#include "kp/scene_render.hpp"

namespace kp {
namespace {

constexpr std::int64_t kPeriod = kKinectFramePeriodUs;
constexpr std::int64_t kT0 = 10'000'000;  // the virtual clock's start (us)
constexpr std::int64_t kS = 1'000'000;    // one second (us)

struct VirtualClock final : Clock {
  std::int64_t t = kT0;
  std::int64_t now_us() override { return t; }
  void sleep_until(std::int64_t t_us) override { t = std::max(t, t_us); }
};

// What a frame's pixels hold.
enum class Content { kScene, kInvalid, kZero, kRandom };

// A window of virtual time [from, to) (us after kT0).
struct Window {
  std::int64_t from = -1, to = -1;
  bool has(std::int64_t t) const { return from >= 0 && t >= kT0 + from && t < kT0 + to; }
};

// A Kinect as libfreenect shows it to the capture: from each open a frame exposed every 33.3 ms (device
// clock 60 MHz, a new base per open as a reset device has), with the faults a test sets.
class ScriptedKinect final : public DepthDriver {
 public:
  ScriptedKinect(VirtualClock& c, const std::vector<std::uint16_t>& scene) : c_(c), scene_(scene) {}

  Window invalid, zero, random;            // the frames' contents
  Window drop;                             // frames exposed here never arrive; the device clock runs on
  Window duplicate;                        // frames exposed here arrive twice, with the same timestamp
  std::int64_t late_at = -1, late_by = 0;  // the first frame exposed after late_at arrives late_by late
  Window dead;                 // from .from events return LIBUSB_ERROR_NO_DEVICE; no Kinect to open until .to
  std::int64_t stall_at = -1;  // the transfers die: events return 0 and no frame comes, until a reopen
  // The motor's accelerometer: a reading requested is answered this long after (-1: no motor device), inside
  // the events call spanning that time, as libusb completes a transfer; one requested in accel_hang is never
  // answered and times out after KinectMotor::kTimeoutMs.
  std::int64_t accel_latency = -1;
  Window accel_hang;
  AccelSample accel_counts;               // what it reads
  std::vector<std::int64_t> arrivals;     // each frame's callback time (us after kT0)
  std::vector<std::int64_t> accel_asked;  // each request sent (us after kT0)
  int opens = 0, closes = 0;

  bool open(std::uint16_t* buffer, FrameCallback cb, void* user, bool& present) override {
    present = !dead.has(c_.t);
    if (!present) return false;
    ++opens;
    open_ = true;
    buf_ = buffer;
    cb_ = cb;
    user_ = user;
    k_ = 0;
    opened_at_ = c_.t;
    ts_base_ += 123'456'789u;  // a reopened device's clock has nothing to do with the old one's
    stalled_ = false;
    return true;
  }
  void set_buffer(std::uint16_t* buffer) override { buf_ = buffer; }
  int events(std::int64_t timeout_us) override {
    const std::int64_t end = c_.t + timeout_us;
    if (dead.from >= 0 && end >= kT0 + dead.from && c_.t < kT0 + dead.to) {
      c_.t = std::max(c_.t, kT0 + dead.from);
      return LIBUSB_ERROR_NO_DEVICE;  // libfreenect's return when the device is gone
    }
    for (;;) {
      const std::int64_t exposure = opened_at_ + (k_ + 1) * kPeriod;
      if (stall_at >= 0 && exposure >= kT0 + stall_at && !stall_done_) stalled_ = stall_done_ = true;
      const std::int64_t arrival =
          exposure + (late_at >= 0 && exposure >= kT0 + late_at && !late_done_ ? late_by : 0);
      if (accel_pending_ && accel_done_at_ <= end && (stalled_ || accel_done_at_ < arrival)) {
        c_.t = std::max(c_.t, accel_done_at_);
        complete_accel();
        return 0;
      }
      if (stalled_ || arrival > end) {
        c_.t = end;
        return 0;
      }
      c_.t = std::max(c_.t, arrival);
      if (arrival > exposure) late_done_ = true;
      const std::uint32_t ts = ts_base_ + static_cast<std::uint32_t>(k_) * 2'000'000u;
      ++k_;
      if (drop.has(exposure)) continue;
      deliver(exposure, ts);
      if (duplicate.has(exposure)) deliver(exposure, ts);
      return 0;
    }
  }
  void request_accel() override {
    if (!open_ || accel_latency < 0) return;
    if (accel_pending_) {
      ++counters_.busy;
      return;
    }
    accel_asked.push_back(c_.t - kT0);
    accel_pending_ = true;
    accel_hung_ = accel_hang.has(c_.t);
    accel_done_at_ = c_.t + (accel_hung_ ? std::int64_t{KinectMotor::kTimeoutMs} * 1000 : accel_latency);
  }
  bool accel(AccelReading& out) override {
    if (!accel_fresh_) return false;
    accel_fresh_ = false;
    out.g = accel_counts.in_g();
    out.zero = accel_counts.all_zero();
    return true;
  }
  bool has_accel() const override { return accel_latency >= 0; }
  MotorCounters accel_counters() const override { return counters_; }
  void led(bool) override {}
  void close() override {
    if (open_) ++closes;
    open_ = false;
    accel_pending_ = accel_fresh_ = false;
    counters_ = {};
  }
  bool reset_usb() override { return false; }

 private:
  void deliver(std::int64_t exposure, std::uint32_t ts) {
    if (invalid.has(exposure)) {
      std::fill_n(buf_, kPixels, kRawNoReading);
    } else if (zero.has(exposure)) {
      std::fill_n(buf_, kPixels, std::uint16_t{0});
    } else if (random.has(exposure)) {
      std::uniform_int_distribution<int> d(0, 2047);
      for (int i = 0; i < kPixels; ++i) buf_[i] = static_cast<std::uint16_t>(d(rng_));
    } else {
      std::memcpy(buf_, scene_.data(), scene_.size() * sizeof(std::uint16_t));
    }
    arrivals.push_back(c_.t - kT0);
    cb_(user_, ts);
  }
  void complete_accel() {
    accel_pending_ = false;
    if (accel_hung_) {
      ++counters_.timeouts;
    } else {
      ++counters_.readings;
      accel_fresh_ = true;
    }
  }

  VirtualClock& c_;
  const std::vector<std::uint16_t>& scene_;
  std::uint16_t* buf_ = nullptr;
  FrameCallback cb_ = nullptr;
  void* user_ = nullptr;
  std::int64_t k_ = 0, opened_at_ = 0;
  std::uint32_t ts_base_ = 0;
  bool open_ = false, stalled_ = false, stall_done_ = false, late_done_ = false;
  bool accel_pending_ = false, accel_hung_ = false, accel_fresh_ = false;
  std::int64_t accel_done_at_ = 0;
  MotorCounters counters_;
  std::mt19937 rng_{7};
};

// A CAN bus: what is sent, on the virtual clock, with the faults a test sets.
class ScriptedBus final : public CanTransport {
 public:
  explicit ScriptedBus(VirtualClock& c) : c_(c) {}
  Window full;                   // the controller's queue is full (a saturated bus)
  Window down;                   // the interface is down (sends fail and are dropped, as SocketCAN's)
  std::int64_t bus_off_at = -1;  // a bus-off error frame is received
  std::vector<std::pair<std::int64_t, kp_can_frame>> sent;
  std::vector<std::pair<std::int64_t, kp_can_frame>> incoming;  // received at these times (us after kT0)

  SendResult send(const kp_can_frame& f) override {
    if (down.has(c_.t)) {
      if (!lost_) ++stats_.link_losses;
      lost_ = true;
      ++stats_.dropped;
      return SendResult::kError;
    }
    if (lost_) ++stats_.reopens;
    lost_ = false;
    if (full.has(c_.t)) {
      ++stats_.queue_full;
      return SendResult::kQueueFull;
    }
    ++stats_.sent;
    sent.emplace_back(c_.t, f);
    return SendResult::kSent;
  }
  bool receive(kp_can_frame& f, std::int64_t& t) override {
    if (bus_off_at >= 0 && c_.t >= kT0 + bus_off_at) {
      ++stats_.error_frames;
      ++stats_.bus_off;
      bus_off_at = -1;
    }
    if (next_in_ >= incoming.size() || kT0 + incoming[next_in_].first > c_.t) return false;
    t = kT0 + incoming[next_in_].first;
    f = incoming[next_in_++].second;
    ++stats_.received;
    return true;
  }

 private:
  VirtualClock& c_;
  bool lost_ = false;
  std::size_t next_in_ = 0;
};

// The board's lines: the inputs as functions of the virtual time, the LED's writes recorded.
class ScriptedGpio final : public GpioLines {
 public:
  explicit ScriptedGpio(VirtualClock& c) : c_(c) {}
  std::int64_t pull_at = -1;  // the start cord is in until then (us after kT0; -1: always in)
  bool blue = false;          // the team switch
  Window read_fails;          // reads fail here
  std::vector<std::pair<std::int64_t, bool>> led;  // (us after kT0, lit)

  bool has_cord() const override { return true; }
  bool has_team() const override { return true; }
  bool has_led() const override { return true; }
  bool read(bool& cord_in, bool& b) override {
    if (read_fails.has(c_.t)) {
      ++errors_;
      return false;
    }
    cord_in = pull_at < 0 || c_.t < kT0 + pull_at;
    b = blue;
    return true;
  }
  void set_led(bool on) override { led.emplace_back(c_.t - kT0, on); }
  unsigned errors() const override { return errors_; }

 private:
  VirtualClock& c_;
  unsigned errors_ = 0;
};

// One STATUS as sent.
struct SentStatus {
  std::int64_t t;  // virtual time after kT0 (us)
  kp_can_status m;
};

// The scene every normal frame shows: the demo constellation, rendered once.
const Scene& scene() {
  static const Scene s = demo_scene(0);
  return s;
}
const std::vector<std::uint16_t>& scene_frame() {
  static const std::vector<std::uint16_t> f = [] {
    std::vector<std::uint16_t> out(kPixels);
    std::mt19937 rng(3);
    render_depth(scene(), out.data(), rng);
    return out;
  }();
  return f;
}

// The loop wired as `run` wires it, on the virtual clock: the source inline, the bus behind the paced queue.
struct Rig {
  VirtualClock clock;
  ScriptedKinect kinect{clock, scene_frame()};
  ScriptedBus bus{clock};
  GpioLines* gpio = nullptr;         // none, or a ScriptedGpio
  DumpRecorder* recorder = nullptr;  // run --record: the frames ...
  LineSink* bus_log = nullptr;       // ... and the CAN input
  Config cfg;
  RunOptions o;
  LoopTotals totals;
  SourceStats source;
  std::vector<SentStatus> statuses;
  std::vector<std::int64_t> frames_with_detections;  // when a FRAME with count > 0 went out (after kT0)
  std::vector<std::pair<std::int64_t, kp_can_match>> matches;       // MATCH as sent (us after kT0)
  std::vector<std::pair<std::int64_t, kp_can_det_pos>> detections;  // DET_POS as sent (us after kT0)

  Rig() {
    cfg.mount = scene().mount;
    o.rate_hz = 30.0;
    o.tx_burst = 8;
    o.fifo_priority = 0;
    o.cpu = -1;
  }

  // Runs for the given virtual time, then stops as on SIGTERM.
  void run(std::int64_t duration_us) {
    FreenectSource src(kinect, clock,
                       {static_cast<std::int64_t>(cfg.run.stall_reopen_s * 1e6), {}, false, true});
    FramePublisher pub(cfg.can);
    TxQueue tx(bus, o.tx_burst, pub.base() + KP_CAN_FRAME, clock);
    CanBusSink sink(tx, "scripted");
    pub.add(sink);
    LiveLoop loop(cfg, o, scene().pose, pub, {src, clock, &bus, &tx, gpio, nullptr, recorder, bus_log});
    loop.run(kT0 + duration_us);
    ASSERT_TRUE(loop.finish());
    totals = loop.totals();
    source = src.stats();
    for (const auto& [t, f] : bus.sent) {
      kp_can_status st;
      kp_can_frame_header fr;
      if (kp_can_decode_status(&f, pub.base(), &st) == 0) statuses.push_back({t - kT0, st});
      kp_can_match m;
      if (kp_can_decode_match(&f, pub.base(), &m) == 0) matches.emplace_back(t - kT0, m);
      kp_can_det_pos d;
      if (kp_can_decode_det_pos(&f, pub.base(), &d) == 0) detections.emplace_back(t - kT0, d);
      if (kp_can_decode_frame_header(&f, pub.base(), &fr) == 0 && fr.count > 0)
        frames_with_detections.push_back(t - kT0);
    }
  }

  // A STATUS published every period (the last one the stop's), no deadline missed, every device closed;
  // with sent, each also went out on the bus within its period.
  void expect_rate_kept(std::int64_t duration_us, bool sent = true) const {
    const auto expected = static_cast<std::uint64_t>(duration_us / kPeriod);
    EXPECT_GE(totals.statuses, expected);
    EXPECT_LE(totals.statuses, expected + 2);
    EXPECT_EQ(totals.deadline_misses, 0u);
    EXPECT_EQ(kinect.opens, kinect.closes) << "every open device was closed";
    if (!sent) return;
    EXPECT_EQ(statuses.size(), totals.statuses);
    for (std::size_t i = 1; i + 1 < statuses.size(); ++i)
      EXPECT_LE(statuses[i].t - statuses[i - 1].t, kPeriod + 2000) << "STATUS " << i;
    EXPECT_EQ(statuses.back().m.sensor, KP_CAN_SENSOR_STOPPED);
  }
  // The sensor states STATUS reported in [from, to) (us after kT0).
  std::vector<std::uint8_t> sensors(std::int64_t from, std::int64_t to) const {
    std::vector<std::uint8_t> v;
    for (const SentStatus& s : statuses)
      if (s.t >= from && s.t < to && s.m.sensor != KP_CAN_SENSOR_STOPPED) v.push_back(s.m.sensor);
    return v;
  }
  bool all(std::int64_t from, std::int64_t to, std::uint8_t sensor) const {
    const auto v = sensors(from, to);
    return !v.empty() && std::all_of(v.begin(), v.end(), [&](std::uint8_t s) { return s == sensor; });
  }
  bool any(std::int64_t from, std::int64_t to, std::uint8_t sensor) const {
    const auto v = sensors(from, to);
    return std::find(v.begin(), v.end(), sensor) != v.end();
  }
  const kp_can_status& last_status() const { return statuses[statuses.size() - 2].m; }  // before the stop's
  std::size_t detection_frames(std::int64_t from, std::int64_t to) const {
    return static_cast<std::size_t>(std::count_if(frames_with_detections.begin(),
                                                  frames_with_detections.end(),
                                                  [&](std::int64_t t) { return t >= from && t < to; }));
  }
};

TEST(Faults, WithoutAFaultEveryFrameIsProcessedAndStatusSaysOk) {
  Rig r;
  r.run(2 * kS);
  r.expect_rate_kept(2 * kS);
  EXPECT_EQ(r.totals.processed, r.source.frames);
  EXPECT_GE(r.totals.processed, 58u);
  EXPECT_TRUE(r.all(0, 2 * kS, KP_CAN_SENSOR_OK));
  EXPECT_EQ(r.last_status().dropped_frames, 0);
  EXPECT_EQ(r.last_status().can_errors, 0);
  EXPECT_GE(r.detection_frames(0, 2 * kS), 55u);
}

// What the motor's accelerometer reads at the scene's mount, at rest (819 counts per g).
AccelSample counts_at_mount() {
  const double p = scene().mount.pitch_deg * M_PI / 180.0, r = scene().mount.roll_deg * M_PI / 180.0;
  AccelSample a;
  a.accel_x = static_cast<std::int16_t>(std::lround(819.0 * std::sin(r) * std::cos(p)));
  a.accel_y = static_cast<std::int16_t>(std::lround(-819.0 * std::cos(r) * std::cos(p)));
  a.accel_z = static_cast<std::int16_t>(std::lround(819.0 * std::sin(p)));
  return a;
}

// The STATUS messages in [from, to) (us after kT0) with the accelerometer flag, and without.
std::pair<int, int> accel_flags(const Rig& r, std::int64_t from, std::int64_t to) {
  int with = 0, without = 0;
  for (const SentStatus& s : r.statuses) {
    if (s.t < from || s.t >= to || s.m.sensor == KP_CAN_SENSOR_STOPPED) continue;
    ++((s.m.flags & KP_CAN_FLAG_ACCEL) ? with : without);
  }
  return {with, without};
}

TEST(Faults, TheAccelerometerIsPolledAt30HzAndDelaysNoFrame) {
  Rig plain;
  plain.run(2 * kS);
  Rig r;
  r.kinect.accel_latency = 1500;  // a control transfer's round trip
  r.kinect.accel_counts = counts_at_mount();
  r.run(2 * kS);
  r.expect_rate_kept(2 * kS);
  EXPECT_EQ(r.kinect.arrivals, plain.kinect.arrivals) << "every frame arrives when it would without polls";
  EXPECT_EQ(r.totals.processed, r.source.frames);
  ASSERT_GE(r.kinect.accel_asked.size(), 59u);
  EXPECT_LE(r.kinect.accel_asked.size(), 61u);
  for (std::size_t i = 1; i < r.kinect.accel_asked.size();
       ++i) {  // (asked after the events call that is due)
    const std::int64_t gap = r.kinect.accel_asked[i] - r.kinect.accel_asked[i - 1];
    EXPECT_GE(gap, kPeriod - 5000) << i;
    EXPECT_LE(gap, kPeriod + 5000) << i;
  }
  EXPECT_GE(r.source.accel_readings + 1, r.kinect.accel_asked.size())
      << "(the last may be in flight at the stop)";
  EXPECT_EQ(r.source.accel_timeouts, 0u);
  const auto [with, without] = accel_flags(r, 100'000, 2 * kS);
  EXPECT_EQ(without, 0) << "every frame carried a reading";
  EXPECT_GT(with, 50);
  EXPECT_EQ(accel_flags(plain, 0, 2 * kS).first, 0) << "no motor, no accelerometer flag";
}

TEST(Faults, AnAccelerometerThatStopsAnsweringTimesOutAndFramesGoOn) {
  Rig plain;
  plain.run(3 * kS);
  Rig r;
  r.kinect.accel_latency = 1500;
  r.kinect.accel_counts = counts_at_mount();
  r.kinect.accel_hang = {kS, 2 * kS};
  r.run(3 * kS);
  r.expect_rate_kept(3 * kS);
  EXPECT_EQ(r.kinect.arrivals, plain.kinect.arrivals) << "no frame waits for the unanswered transfers";
  EXPECT_EQ(r.totals.processed, r.source.frames);
  // while hung, a transfer times out after 100 ms, the polls meanwhile are skipped, and the next goes out at
  // the next 33 ms poll: one every 133 ms
  EXPECT_GE(r.source.accel_timeouts, 7u);
  EXPECT_LE(r.source.accel_timeouts, 8u);
  EXPECT_GE(r.source.accel_readings, 55u);
  EXPECT_EQ(accel_flags(r, 1'200'000, 2 * kS).first, 0) << "no reading, no accelerometer flag";
  EXPECT_EQ(accel_flags(r, 2'300'000, 3 * kS).second, 0) << "readings again once it answers";
  EXPECT_EQ(accel_flags(r, 100'000, kS).second, 0);
}

TEST(Faults, AnAccelerometerReadingZeroIsSaidAndLeftOut) {
  Rig r;
  r.kinect.accel_latency = 1500;  // accel_counts stay zero: a 1473's motor
  r.run(kS);
  r.expect_rate_kept(kS);
  EXPECT_TRUE(r.source.accel_zero);
  EXPECT_GE(r.source.accel_readings, 29u);
  EXPECT_EQ(accel_flags(r, 0, kS).first, 0);
  EXPECT_TRUE(r.all(100'000, kS, KP_CAN_SENSOR_OK));
}

TEST(Faults, DroppedFramesAreCountedFromTheDeviceClock) {
  Rig r;
  r.kinect.drop = {kS, kS + 200'000};  // 6 frames
  r.run(2 * kS);
  r.expect_rate_kept(2 * kS);
  EXPECT_EQ(r.source.dropped, 6u);
  EXPECT_EQ(r.last_status().dropped_frames, 6);
  EXPECT_TRUE(r.any(kS + 100'000, kS + 200'000, KP_CAN_SENSOR_STALLED));  // 200 ms without a frame
  EXPECT_TRUE(r.all(kS + 300'000, 2 * kS, KP_CAN_SENSOR_OK));
  EXPECT_EQ(r.source.stall_reopens, 0u);
}

TEST(Faults, ALateFrameIsProcessedWithoutADropOrAStall) {
  Rig r;
  r.kinect.late_at = kS;
  r.kinect.late_by = 20'000;  // 53 ms between two arrivals: under the two periods of "stalled"
  r.run(2 * kS);
  r.expect_rate_kept(2 * kS);
  EXPECT_EQ(r.source.dropped, 0u);
  EXPECT_EQ(r.totals.processed, r.source.frames);
  EXPECT_TRUE(r.all(0, 2 * kS, KP_CAN_SENSOR_OK));
}

TEST(Faults, DuplicatedFramesAreProcessedOnceAndCounted) {
  Rig r;
  r.kinect.duplicate = {kS, kS + 300'000};  // 9 frames twice
  r.run(2 * kS);
  r.expect_rate_kept(2 * kS);
  EXPECT_EQ(r.source.duplicates, 9u);
  EXPECT_EQ(r.totals.processed, r.source.frames);
  EXPECT_EQ(r.last_status().dropped_frames, 9);
  EXPECT_TRUE(r.all(0, 2 * kS, KP_CAN_SENSOR_OK));
}

TEST(Faults, AllInvalidFramesSayBlindAndDetectNothing) {
  Rig r;
  r.kinect.invalid = {kS, 2 * kS};
  r.run(3 * kS);
  r.expect_rate_kept(3 * kS);
  EXPECT_EQ(r.totals.processed, r.source.frames);
  for (const SentStatus& s : r.statuses) {
    if (s.t > kS + 100'000 && s.t < 2 * kS) {
      EXPECT_TRUE(s.m.flags & KP_CAN_FLAG_BLIND) << s.t;
    }
    if (s.t > 2 * kS + 100'000 && s.m.sensor == KP_CAN_SENSOR_OK) {
      EXPECT_FALSE(s.m.flags & KP_CAN_FLAG_BLIND);
    }
  }
  EXPECT_EQ(r.detection_frames(kS + 50'000, 2 * kS), 0u);
  EXPECT_GE(r.detection_frames(2 * kS + 50'000, 3 * kS), 25u);
}

TEST(Faults, AllZeroFramesSayBlindAndDetectNothing) {
  Rig r;
  r.kinect.zero = {kS, 2 * kS};
  r.run(3 * kS);
  r.expect_rate_kept(3 * kS);
  for (const SentStatus& s : r.statuses)
    if (s.t > kS + 100'000 && s.t < 2 * kS) {
      EXPECT_TRUE(s.m.flags & KP_CAN_FLAG_BLIND) << s.t;
    }
  EXPECT_EQ(r.detection_frames(kS + 50'000, 2 * kS), 0u);
  EXPECT_GE(r.detection_frames(2 * kS + 50'000, 3 * kS), 25u);
}

TEST(Faults, RandomFramesKeepTheRateAndTheProtocol) {
  Rig r;
  r.kinect.random = {0, 2 * kS};
  r.run(3 * kS);
  r.expect_rate_kept(3 * kS);
  EXPECT_EQ(r.totals.processed, r.source.frames);
  EXPECT_TRUE(r.all(0, 3 * kS, KP_CAN_SENSOR_OK));
  for (const auto& [t, f] : r.bus.sent) EXPECT_LE(f.dlc, 8);
  EXPECT_GE(r.detection_frames(2 * kS + 50'000, 3 * kS), 25u);
}

TEST(Faults, ADeviceThatDiesIsReopenedWithoutFalseDrops) {
  Rig r;
  r.kinect.dead = {kS, kS + 500'000};
  r.run(3 * kS);
  r.expect_rate_kept(3 * kS);
  EXPECT_TRUE(r.all(kS + 20'000, kS + 500'000, KP_CAN_SENSOR_NONE));
  EXPECT_EQ(r.source.reopens, 1u);
  EXPECT_EQ(r.kinect.opens, 2);
  // the reopened device's clock starts elsewhere: no gap is counted against the old one
  EXPECT_EQ(r.source.dropped, 0u);
  EXPECT_EQ(r.last_status().dropped_frames, 0);
  // back within the back-off (100, 200, then 400 ms) after the Kinect returns
  EXPECT_TRUE(r.all(kS + 1'000'000, 3 * kS, KP_CAN_SENSOR_OK));
  EXPECT_GE(r.detection_frames(2 * kS, 3 * kS), 28u);
}

TEST(Faults, AStallSaysStalledAndEndsInAReopen) {
  Rig r;
  r.kinect.stall_at = kS;
  r.run(3 * kS);
  r.expect_rate_kept(3 * kS);
  EXPECT_TRUE(r.all(kS + 100'000, kS + 900'000, KP_CAN_SENSOR_STALLED));
  EXPECT_EQ(r.source.stall_reopens, 1u);
  EXPECT_EQ(r.kinect.opens, 2);
  EXPECT_EQ(r.source.dropped, 0u);
  EXPECT_TRUE(r.all(2 * kS + 100'000, 3 * kS, KP_CAN_SENSOR_OK));
  EXPECT_GE(r.detection_frames(2 * kS + 100'000, 3 * kS), 25u);
}

TEST(Faults, ASaturatedBusLosesStaleFramesCountsThemAndRecovers) {
  Rig r;
  r.bus.full = {kS, kS + 500'000};
  r.run(3 * kS);
  r.expect_rate_kept(3 * kS, false);
  EXPECT_GT(r.bus.stats().queue_full, 0u);
  // nothing went out while full; then STATUS every period again
  for (const SentStatus& s : r.statuses) EXPECT_FALSE(s.t >= kS && s.t < kS + 500'000) << s.t;
  EXPECT_GE(r.sensors(kS + 600'000, 3 * kS).size(), 41u);  // 1.4 s of periods
  EXPECT_GT(r.last_status().can_errors, 0);                // the frames that went stale in the queue
  EXPECT_EQ(r.last_status().can_errors, static_cast<std::uint8_t>(r.bus.stats().dropped));
  EXPECT_GE(r.detection_frames(kS + 600'000, 3 * kS), 40u);
}

TEST(Faults, ABusOffErrorFrameIsFlaggedOnceAndCounted) {
  Rig r;
  r.bus.bus_off_at = kS;
  r.run(2 * kS);
  r.expect_rate_kept(2 * kS);
  const auto flagged = std::count_if(r.statuses.begin(), r.statuses.end(),
                                     [](const SentStatus& s) { return s.m.flags & KP_CAN_FLAG_BUS_ERROR; });
  EXPECT_EQ(flagged, 1);
  EXPECT_EQ(r.last_status().can_errors, 1);
  EXPECT_EQ(r.bus.stats().bus_off, 1u);
}

TEST(Faults, AnInterfaceDownAndUpDropsCountsAndRecovers) {
  Rig r;
  r.bus.down = {kS, kS + 500'000};
  r.run(3 * kS);
  r.expect_rate_kept(3 * kS, false);
  EXPECT_EQ(r.bus.stats().link_losses, 1u);
  EXPECT_EQ(r.bus.stats().reopens, 1u);
  // 15 STATUS and every frame's messages of the half second (the counter goes mod 256)
  EXPECT_GT(r.bus.stats().dropped, 15u);
  EXPECT_EQ(r.last_status().can_errors, static_cast<std::uint8_t>(r.bus.stats().dropped));
  const auto back = std::find_if(r.frames_with_detections.begin(), r.frames_with_detections.end(),
                                 [](std::int64_t t) { return t >= kS + 500'000; });
  ASSERT_NE(back, r.frames_with_detections.end());
  EXPECT_LE(*back - (kS + 500'000), 30 * kPeriod);  // within 30 STATUS cycles
  EXPECT_TRUE(r.all(0, 3 * kS, KP_CAN_SENSOR_OK));
}

// run --record on the virtual clock: the rate is kept, every processed frame is in the dump, and every CAN
// frame received is in the candump log, on the dump's clock (what replay --can-in needs).
TEST(Faults, RecordingInsideTheLoopKeepsTheRateAndSavesTheFramesAndTheBusInput) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("kp_faults_record_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  Rig r;
  for (int k = 0; k < 200; ++k) {  // the controller's POSE at 100 Hz
    kp_can_pose p{static_cast<std::int16_t>(100 + k), 1050, 0, static_cast<std::uint16_t>(10 * k)};
    kp_can_frame f;
    kp_can_encode_pose(&p, KP_CAN_DEFAULT_BASE_ID, &f);
    r.bus.incoming.emplace_back(10000 * k, f);
  }
  DumpRecorder rec(128);  // more buffers than frames: the virtual clock outruns any disk
  std::string err;
  ASSERT_TRUE(rec.open(dir.string(), err)) << err;
  LineFile log;
  ASSERT_TRUE(log.open((dir / "can-in.log").string(), err)) << err;
  r.recorder = &rec;
  r.bus_log = &log;
  r.run(2 * kS);
  r.expect_rate_kept(2 * kS);
  ASSERT_TRUE(rec.finish(err)) << err;
  ASSERT_TRUE(log.close(err)) << err;
  EXPECT_EQ(rec.stats().written, r.totals.processed);
  DumpReader dump;
  ASSERT_TRUE(dump.open(dir.string(), err)) << err;
  std::vector<double> frame_times;
  for (const DumpEntry& e : dump.entries())
    if (e.kind == DumpEntry::Kind::kDepth) frame_times.push_back(e.host_time_s);
  EXPECT_EQ(frame_times.size(), r.totals.processed);
  std::ifstream in(dir / "can-in.log");
  std::vector<CanLogEntry> lines;
  for (std::string l; std::getline(in, l);) {
    CanLogEntry e;
    ASSERT_TRUE(parse_can_log_line(l, e, err)) << l << ": " << err;
    lines.push_back(e);
  }
  ASSERT_EQ(lines.size(), 200u);  // 2 s of POSE at 100 Hz
  for (std::size_t k = 0; k < lines.size(); ++k) {
    EXPECT_EQ(std::memcmp(lines[k].frame.data, r.bus.incoming[k].second.data, 8), 0) << k;
    if (k > 0) {
      EXPECT_NEAR(lines[k].time_s - lines[k - 1].time_s, 0.010, 1e-5) << k;
    }
  }
  // one clock: the poses span the frames' host times
  EXPECT_LE(lines.front().time_s, frame_times.front());
  EXPECT_GE(lines.back().time_s + 0.05, frame_times.back());
  std::filesystem::remove_all(dir);
}

// The share of the LED's writes in [from, to) (us after kT0) that lit it.
double lit_share(const ScriptedGpio& g, std::int64_t from, std::int64_t to) {
  int lit = 0, all = 0;
  for (const auto& [t, on] : g.led) {
    if (t < from || t >= to) continue;
    ++all;
    lit += on ? 1 : 0;
  }
  return all == 0 ? -1.0 : static_cast<double>(lit) / all;
}

TEST(BoardIo, PullingTheCordStartsTheMatchAndMatchCountsItsTime) {
  Rig r;
  ScriptedGpio g(r.clock);
  g.pull_at = kS;
  g.blue = true;
  r.gpio = &g;
  r.cfg.match.length_s = 1.5;
  r.run(3 * kS);
  r.expect_rate_kept(3 * kS);
  // one per cycle from the inputs' debounce on (the stop sends a last STATUS only)
  ASSERT_GE(r.matches.size(), r.statuses.size() - 3);
  EXPECT_LE(r.matches.front().first, 100'000);
  for (const auto& [t, m] : r.matches) {
    EXPECT_EQ(m.colour, KP_CAN_COLOUR_BLUE);
    EXPECT_EQ(m.match_length_s, 2);  // 1.5 s, rounded to whole seconds
    if (t > 100'000 && t < kS) {
      EXPECT_EQ(m.phase, KP_CAN_MATCH_WAITING) << t;
      EXPECT_EQ(m.cord_in, 1) << t;
    }
    if (t > kS + 100'000 && t < 2 * kS + 400'000) {
      EXPECT_EQ(m.phase, KP_CAN_MATCH_RUNNING) << t;
      EXPECT_EQ(m.cord_in, 0) << t;
      // the time from the pull, as the first sample after it saw it (at most a period late), in 0.1 s
      EXPECT_NEAR(m.match_time_100ms, (t - kS) / 100'000.0, 1.0) << t;
    }
    if (t > 2 * kS + 600'000) {
      EXPECT_EQ(m.phase, KP_CAN_MATCH_OVER) << t;
      EXPECT_EQ(m.match_time_100ms, 15) << t;
    }
  }
}

TEST(BoardIo, TheTeamSwitchSelectsTheStartAreaBoxesOfItsColour) {
  for (const bool blue : {false, true}) {
    Rig r;
    ScriptedGpio g(r.clock);
    g.blue = blue;
    r.gpio = &g;
    Box3 red{1070, 1230, 970, 1130, 0, 500, 0};        // the pawn at (1150, 1050)
    Box3 blue_box{1770, 1930, 1320, 1480, 0, 500, 1};  // the pawn at (1850, 1400)
    r.cfg.field.static_map = {red, blue_box};
    r.run(kS);
    int near_red = 0, near_blue = 0;
    for (const auto& [t, d] : r.detections) {
      if (t < 200'000) continue;  // from the first frames after the switch's debounce
      near_red += std::abs(d.x_mm - 1150) < 60 && std::abs(d.y_mm - 1050) < 60 ? 1 : 0;
      near_blue += std::abs(d.x_mm - 1850) < 60 && std::abs(d.y_mm - 1400) < 60 ? 1 : 0;
    }
    // the robot of one colour masks its own start area, and sees the other's
    EXPECT_EQ(blue ? near_blue : near_red, 0) << (blue ? "blue" : "red");
    EXPECT_GE(blue ? near_red : near_blue, 20) << (blue ? "blue" : "red");
  }
}

TEST(BoardIo, TheLedShowsPoseNoSensorAndErrorApart) {
  Rig r;
  ScriptedGpio g(r.clock);
  r.gpio = &g;
  r.kinect.dead = {kS, 2 * kS + 500'000};
  r.bus.bus_off_at = 3 * kS;
  r.run(6 * kS);
  EXPECT_DOUBLE_EQ(lit_share(g, 100'000, kS), 1.0);                      // running with a pose: on
  EXPECT_NEAR(lit_share(g, kS + 100'000, 2 * kS + 100'000), 0.1, 0.04);  // no sensor: a flash a second
  EXPECT_DOUBLE_EQ(lit_share(g, 2 * kS + 600'000, 3 * kS), 1.0);         // back
  EXPECT_NEAR(lit_share(g, 3 * kS + 100'000, 5 * kS), 0.5, 0.06);        // a bus error: 5 Hz for 2 s
  EXPECT_DOUBLE_EQ(lit_share(g, 5 * kS + 100'000, 6 * kS - 100'000), 1.0);
  EXPECT_FALSE(g.led.back().second);  // out when the firmware stops
}

TEST(BoardIo, FailedReadsShowAnErrorAndKeepTheMatchAsItWas) {
  Rig r;
  ScriptedGpio g(r.clock);
  r.gpio = &g;
  g.read_fails = {kS, 2 * kS};
  r.run(3 * kS);
  r.expect_rate_kept(3 * kS);
  EXPECT_NEAR(lit_share(g, kS, 2 * kS), 0.5, 0.06);
  EXPECT_DOUBLE_EQ(lit_share(g, 2 * kS + 100'000, 3 * kS - 100'000), 1.0);
  for (const auto& [t, m] : r.matches) EXPECT_EQ(m.phase, KP_CAN_MATCH_WAITING) << t;
}

}  // namespace
}  // namespace kp
