// The fixed-rate loop: frames processed as they arrive (the newest wins), status published on a timer even
// when frames stop, deadline misses counted; nothing here waits on I/O except the bounded wait for the next
// frame.
#include "kp/live_loop.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "kp/can_encoder.hpp"
#include "kp/realtime.hpp"
#include "kp/status_led.hpp"

namespace kp {

LiveLoop::LiveLoop(const Config& cfg, const RunOptions& o, std::optional<Pose2D> pose, FramePublisher& pub,
                   LoopIo io)
    : cfg_(cfg),
      o_(o),
      pose_(pose),
      pub_(pub),
      io_(io),
      pipeline_(cfg),
      can_in_(pub.base(), {}),
      capture_clock_(static_cast<std::int64_t>(cfg.run.exposure_to_arrival_ms * 1000.0)) {
  if (io_.gpio && (io_.gpio->has_cord() || io_.gpio->has_team()))
    match_.emplace(cfg.match.length_s, static_cast<std::int64_t>(cfg.gpio.debounce_ms * 1000.0));
  if (io_.bus_log) bus_log_.emplace(*io_.bus_log, "can0");
  wall_offset_us_ = system_offset_us(io_.clock);
}

// The board's inputs and LED, once per status cycle: the match clock and the team's boxes of the static map
// from the inputs, MATCH after STATUS, and the LED's pattern.
void LiveLoop::board_tick(std::int64_t now, const StatusInputs& si) {
  if (!io_.gpio) return;
  if (si.bus_error) last_bus_error_us_ = now;
  bool cord_in = false, blue = false;
  const bool read = io_.gpio->read(cord_in, blue);
  if (match_) {
    if (read) match_->sample(cord_in, blue, now);
    if (io_.gpio->has_team()) pipeline_.set_team(match_->team());
    if (match_->known()) pub_.match(match_->at(now), static_cast<double>(now) * 1e-6);
  }
  const bool error = !read || (last_bus_error_us_ >= 0 && now - last_bus_error_us_ < 2000000);
  io_.gpio->set_led(led_lit(led_pattern(si.sensor, si.pose, error), now));
}

// Poses and commands from the motion controller, stamped by the kernel on receipt.
void LiveLoop::receive() {
  if (!io_.bus) return;
  kp_can_frame in;
  std::int64_t t_in = 0;
  while (io_.bus->receive(in, t_in)) {
    can_in_.feed(in, t_in);
    if (bus_log_) bus_log_->write(in, wall_s(t_in));  // (behind a bounded queue: never waits)
  }
  if (can_in_.take_reset_request())
    counters_.reset(raw_counters(io_.source.stats(), misses_, io_.bus->stats()));
  io_.source.identify_until(can_in_.identify_until_us());
}

// Processes and publishes one frame; false once max_frames are done.
bool LiveLoop::process(const SourceFrame& f) {
  // the pose of the exposure, not of the arrival (a frame later: 3 cm at 1 m/s, 6 deg at 180 deg/s)
  const std::int64_t exposure = capture_clock_.exposure_us(f.device_timestamp, f.arrival_us);
  const std::optional<Pose2D> frame_pose = pose_ ? pose_ : can_in_.pose_at(exposure);
  pose_used_ = frame_pose.has_value();
  const FrameResult& r = pipeline_.process(f.raw, f.device_timestamp, frame_pose, f.accel);
  const std::int64_t done = io_.clock.now_us();
  if (done - f.arrival_us > period_us_) ++misses_;  // the processing budget: from the arrival
  const std::int64_t latency = done - exposure;     // the bus's: from the exposure (FRAME.latency at send)
  floor_fitted_ = r.floor.fitted;
  pitch_in_use_ = r.attitude.aimed.pitch_deg;
  const AttitudeMode mode = cfg_.attitude.mode;
  accel_in_use_ = (mode == AttitudeMode::kFused || mode == AttitudeMode::kAccel) &&
                  (r.attitude.accel_use == AccelUse::kUsed || r.attitude.accel_use == AccelUse::kRejected);
  blind_ = r.filter.valid_depth < static_cast<std::uint32_t>((1.0 - cfg_.run.blind_fraction) * kPixels);
  last_latency_100us_ = can_u16(static_cast<double>(latency) / 100.0);
  CanFrameInfo info;
  info.sequence = static_cast<std::uint8_t>(processed_);
  info.latency_100us = last_latency_100us_;
  info.capture_ms = static_cast<std::uint16_t>(((exposure - t_start_) / 1000) & 0xFFFF);
  info.enabled = can_in_.enabled();
  info.blind = blind_;
  if (match_ && io_.gpio->has_cord()) info.match_time_s = std::max(match_->time_s(exposure), 0.0);
  pub_.frame(r, info, static_cast<double>(done) * 1e-6, latency);
  if (io_.tx) next_pump_ = io_.clock.now_us() + o_.tx_tick_us;
  if (io_.recorder)  // after the messages: a copy into a free buffer, or a frame counted as dropped
    io_.recorder->push(f.raw, wall_s(f.arrival_us), f.device_timestamp,
                       f.accel ? std::optional<AccelSample>(AccelSample::from_g(*f.accel)) : std::nullopt);
  ++processed_;
  return o_.max_frames <= 0 || processed_ < static_cast<std::uint64_t>(o_.max_frames);
}

// What STATUS says at now.
StatusInputs LiveLoop::status_inputs(std::int64_t now) {
  const SourceStats ss = io_.source.stats();
  const CanTransportStats ts = io_.bus ? io_.bus->stats() : CanTransportStats{};
  StatusInputs si;
  si.enabled = can_in_.enabled();
  si.pose = pose_used_;
  si.floor_fitted = floor_fitted_;
  si.blind = blind_;
  si.sensor = static_cast<std::uint8_t>(io_.source.state_at(now));
  si.rate_hz = rate_hz_;
  si.latency_us = last_latency_100us_ * 100.0;
  counters_.fill(raw_counters(ss, misses_, ts), si);
  si.pitch_deg = processed_ > 0 ? pitch_in_use_ : cfg_.mount.pitch_deg;
  si.accel = accel_in_use_;
  return si;
}

// The status goes out every cycle, frames or not; the watchdog is fed as long as the loop cycles.
void LiveLoop::status_tick(std::int64_t now) {
  if (now - last_rate_t_ >= 1000000) {
    rate_hz_ =
        static_cast<double>(processed_ - last_processed_) * 1e6 / static_cast<double>(now - last_rate_t_);
    last_processed_ = processed_;
    last_rate_t_ = now;
  }
  const StatusInputs si = status_inputs(now);
  pub_.status(si, static_cast<double>(now) * 1e-6);
  ++statuses_;
  board_tick(now, si);
  if (io_.tx) next_pump_ = now + o_.tx_tick_us;
  notify_.watchdog(now);
  next_status_ += period_us_;
  if (next_status_ < now) next_status_ = now + period_us_;
}

void LiveLoop::run(std::int64_t until_us) {
  io_.source.start();  // (before the loop's own settings: the capture thread does not inherit them)
  apply_thread_settings({o_.fifo_priority, o_.cpu}, "loop thread");
  notify_.send("READY=1");
  period_us_ = static_cast<std::int64_t>(1e6 / o_.rate_hz);
  t_start_ = last_rate_t_ = next_pump_ = io_.clock.now_us();
  next_status_ = t_start_ + period_us_;
  TxQueue* tx = io_.tx;
  while (!stopping() && io_.clock.now_us() < until_us) {
    // wake for the next frame, the status tick, or the next pacing tick while frames wait to be sent
    const std::int64_t deadline = tx && !tx->empty() ? std::min(next_status_, next_pump_) : next_status_;
    SourceFrame f;
    const bool got = io_.source.take(f, deadline);
    receive();
    if (got && !process(f)) break;
    const std::int64_t now = io_.clock.now_us();
    if (now >= next_status_) status_tick(now);
    if (tx && !tx->empty() && now >= next_pump_) {
      tx->pump();
      next_pump_ = now + o_.tx_tick_us;
    }
    if (io_.source.state() == SensorState::kEnd && !io_.source.pending())
      break;  // the dump is over and all taken
  }
}

// Sends what the queue holds (bounded: at most 50 pacing ticks).
void LiveLoop::drain() {
  for (int k = 0; io_.tx && k < 50 && !io_.tx->empty(); ++k) {
    io_.tx->pump();
    io_.clock.sleep_until(io_.clock.now_us() + o_.tx_tick_us);
  }
}

bool LiveLoop::finish() {
  drain();
  const bool end = io_.source.state() == SensorState::kEnd;
  StatusInputs last = status_inputs(io_.clock.now_us());
  last.enabled = false;
  last.sensor = static_cast<std::uint8_t>(SensorState::kStopped);
  pub_.status(last, static_cast<double>(io_.clock.now_us()) * 1e-6);
  ++statuses_;
  drain();
  notify_.send("STOPPING=1");
  if (io_.gpio) io_.gpio->set_led(false);
  constexpr std::int64_t kStopUs = 800000;  // with the rest, well within the 1 s an orderly stop may take
  if (!io_.source.stop_within(kStopUs)) return false;
  const SourceStats ss = io_.source.stats();
  const CanTransportStats ts = io_.bus ? io_.bus->stats() : CanTransportStats{};
  spdlog::info(
      "{}: {} frames processed, {} delivered, {} skipped, {} dropped, {} deadline misses, {} reopens ({} "
      "after "
      "a stall); CAN: {} sent, {} queue full, {} dropped, {} received, {} malformed, {} error frames, {} "
      "bus-off",
      end ? "end of dump" : (stopping() ? "stopped" : "done"), processed_, ss.frames, ss.skipped, ss.dropped,
      misses_, ss.reopens, ss.stall_reopens, ts.sent, ts.queue_full, ts.dropped, ts.received,
      can_in_.stats().malformed, ts.error_frames, ts.bus_off);
  return true;
}

}  // namespace kp
