// The fixed-rate loop: frames processed as they arrive (the newest wins), status published on a timer even
// when frames stop, deadline misses counted; nothing here waits on I/O except the bounded wait for the next
// frame.
#include "kp/run_loop.hpp"

#include <fmt/format.h>
#include <sched.h>
#include <spdlog/spdlog.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <optional>
#include <thread>

#include "kp/can_bus_sink.hpp"
#include "kp/can_input.hpp"
#include "kp/can_transport.hpp"
#include "kp/capture_clock.hpp"
#include "kp/config.hpp"
#include "kp/freenect_source.hpp"
#include "kp/line_output.hpp"
#include "kp/pipeline.hpp"
#include "kp/pose_log.hpp"
#include "kp/publisher.hpp"
#include "kp/sd_notify.hpp"
#include "kp/simd.hpp"
#include "kp/status_counters.hpp"

namespace kp {

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

// mlockall (for the whole process); refused, it is reported and the loop runs without it.
void apply_mlock(const RunOptions& o) {
  if (o.mlock && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
    spdlog::warn("mlockall refused: {} (raise LimitMEMLOCK= or run with CAP_IPC_LOCK)", std::strerror(errno));
}

// The command line over the config's [run] section; false with a message on a conflict or a bad pose.
bool resolve_options(const RunOptions& cli, const Config& cfg, RunOptions& o, std::optional<Pose2D>& pose,
                     std::string& error) {
  o = cli;
  if (o.can.empty()) o.can = cfg.run.can_interface;
  if (o.rate_hz <= 0.0) o.rate_hz = cfg.run.rate_hz;
  if (o.fifo_priority < 0) o.fifo_priority = cfg.run.fifo_priority;
  o.mlock = o.mlock || cfg.run.mlock;
  if (o.cpu < -1) o.cpu = cfg.run.cpu;
  if (o.tx_burst <= 0) o.tx_burst = cfg.run.tx_burst;
  if (!o.can.empty() && !o.can_log.empty()) {
    error = fmt::format("--can-log and a CAN interface ({}) exclude each other", o.can);
    return false;
  }
  Pose2D p;
  if (!o.pose.empty() && !parse_pose_arg(o.pose, p, error)) return false;
  if (!o.pose.empty()) pose = p;
  return true;
}

// The loop's outputs: JSON Lines, the CAN bus (SocketCAN or a candump log) behind the paced queue, a summary.
// The files are written by a thread each, behind a bounded queue: the loop never waits on a disk.
struct LiveOutputs {
  LineFile out_file, can_file;
  std::optional<AsyncLines> out_q, can_q;
  std::unique_ptr<CanTransport> transport;
  std::optional<TxQueue> tx;
  std::optional<JsonLinesSink> json;
  std::optional<CanBusSink> bus;
  std::optional<SummarySink> summary;

  bool open(const RunOptions& o, FramePublisher& pub, std::string& error) {
    if (!o.out.empty() && !out_file.open(o.out, error)) return false;
    if (!o.can_log.empty() && !can_file.open(o.can_log, error)) return false;
    if (!o.can.empty()) {
      auto sc = std::make_unique<SocketCanTransport>();
      if (!sc->open(o.can, pub.base(), error)) return false;
      transport = std::move(sc);
    } else if (!o.can_log.empty()) {
      can_q.emplace(can_file).start();
      transport = std::make_unique<LogCanTransport>(*can_q, "can0");
    }
    if (!o.out.empty()) pub.add(json.emplace(out_q.emplace(out_file), o.out));
    if (out_q) out_q->start();
    if (transport)
      pub.add(bus.emplace(tx.emplace(*transport, o.tx_burst, pub.base() + KP_CAN_FRAME),
                          o.can.empty() ? o.can_log : o.can));
    if (o.summary) pub.add(summary.emplace());
    return true;
  }

  // Writes what the queues hold, stops their threads and closes the files; false (each error logged) if a
  // write or a close failed. Lines the full queues dropped are counted in the log.
  bool close() {
    bool ok = true;
    for (auto [q, f] : {std::pair{&out_q, &out_file}, std::pair{&can_q, &can_file}}) {
      if (!*q) continue;
      (*q)->finish();
      if ((*q)->dropped() > 0)
        spdlog::warn("{}: {} lines dropped (the disk did not keep up)", f->name(), (*q)->dropped());
      std::string e;
      if (!f->close(e)) {
        spdlog::error("{}", e);
        ok = false;
      }
    }
    return ok;
  }
};

// One run of the loop: its clock, counters and the state the next STATUS reports.
class LiveLoop {
 public:
  LiveLoop(const Config& cfg, const RunOptions& o, std::optional<Pose2D> pose, FramePublisher& pub,
           LiveOutputs& outs)
      : cfg_(cfg),
        o_(o),
        pose_(pose),
        pub_(pub),
        outs_(outs),
        pipeline_(cfg),
        can_in_(pub.base(), {}),
        clock_(static_cast<std::int64_t>(cfg.run.exposure_to_arrival_ms * 1000.0)),
        source_(static_cast<std::int64_t>(cfg.run.stall_reopen_s * 1e6),
                {cfg.run.capture_fifo_priority, cfg.run.capture_cpu}) {}

  void run();
  bool finish();

 private:
  void receive();
  bool process(const SourceFrame& f);
  StatusInputs status_inputs(std::int64_t now);
  void status_tick(std::int64_t now);
  void drain();

  const Config& cfg_;
  const RunOptions& o_;
  std::optional<Pose2D> pose_;
  FramePublisher& pub_;
  LiveOutputs& outs_;
  Pipeline pipeline_;
  CanInput can_in_;
  CaptureClock clock_;
  SdNotifier notify_;
  FreenectSource source_;
  std::int64_t period_us_ = 0, t_start_ = 0, next_status_ = 0, next_pump_ = 0, last_rate_t_ = 0;
  std::uint64_t processed_ = 0, misses_ = 0, last_processed_ = 0;
  std::uint16_t last_latency_100us_ = 0;
  StatusCounters counters_;
  double rate_hz_ = 0.0;
  bool floor_fitted_ = false, pose_used_ = false, blind_ = false;
};

// Poses and commands from the motion controller, stamped by the kernel on receipt.
void LiveLoop::receive() {
  if (!outs_.transport) return;
  kp_can_frame in;
  std::int64_t t_in = 0;
  while (outs_.transport->receive(in, t_in)) can_in_.feed(in, t_in);
  if (can_in_.take_reset_request())
    counters_.reset(raw_counters(source_.stats(), misses_, outs_.transport->stats()));
  source_.identify_until(can_in_.identify_until_us());
}

// Processes and publishes one frame; false once max_frames are done.
bool LiveLoop::process(const SourceFrame& f) {
  // the pose of the exposure, not of the arrival (a frame later: 3 cm at 1 m/s, 6 deg at 180 deg/s)
  const std::int64_t exposure = clock_.exposure_us(f.device_timestamp, f.arrival_us);
  const std::optional<Pose2D> frame_pose = pose_ ? pose_ : can_in_.pose_at(exposure);
  pose_used_ = frame_pose.has_value();
  const FrameResult& r = pipeline_.process(f.raw, f.device_timestamp, frame_pose);
  const std::int64_t done = FreenectSource::now_us();
  if (done - f.arrival_us > period_us_) ++misses_;  // the processing budget: from the arrival
  const std::int64_t latency = done - exposure;     // the bus's: from the exposure (FRAME.latency at send)
  floor_fitted_ = r.floor.fitted;
  blind_ = r.filter.valid_depth < static_cast<std::uint32_t>((1.0 - cfg_.run.blind_fraction) * kPixels);
  last_latency_100us_ = can_u16(static_cast<double>(latency) / 100.0);
  CanFrameInfo info;
  info.sequence = static_cast<std::uint8_t>(processed_);
  info.latency_100us = last_latency_100us_;
  info.capture_ms = static_cast<std::uint16_t>(((exposure - t_start_) / 1000) & 0xFFFF);
  info.enabled = can_in_.enabled();
  info.blind = blind_;
  pub_.frame(r, info, static_cast<double>(done) * 1e-6, latency);
  if (outs_.tx) next_pump_ = FreenectSource::now_us() + o_.tx_tick_us;
  ++processed_;
  return o_.max_frames <= 0 || processed_ < static_cast<std::uint64_t>(o_.max_frames);
}

// What STATUS says at now.
StatusInputs LiveLoop::status_inputs(std::int64_t now) {
  const SourceStats ss = source_.stats();
  const CanTransportStats ts = outs_.transport ? outs_.transport->stats() : CanTransportStats{};
  StatusInputs si;
  si.enabled = can_in_.enabled();
  si.pose = pose_used_;
  si.floor_fitted = floor_fitted_;
  si.blind = blind_;
  si.sensor = static_cast<std::uint8_t>(source_.state_at(now));
  si.rate_hz = rate_hz_;
  si.latency_us = last_latency_100us_ * 100.0;
  counters_.fill(raw_counters(ss, misses_, ts), si);
  si.pitch_deg = ss.accel_valid ? ss.accel_pitch_deg : cfg_.mount.pitch_deg;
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
  pub_.status(status_inputs(now), static_cast<double>(now) * 1e-6);
  if (outs_.tx) next_pump_ = now + o_.tx_tick_us;
  notify_.watchdog(now);
  next_status_ += period_us_;
  if (next_status_ < now) next_status_ = now + period_us_;
}

void LiveLoop::run() {
  source_.start();  // (before the loop's own settings: the capture thread does not inherit them)
  apply_thread_settings({o_.fifo_priority, o_.cpu}, "loop thread");
  notify_.send("READY=1");
  period_us_ = static_cast<std::int64_t>(1e6 / o_.rate_hz);
  t_start_ = last_rate_t_ = next_pump_ = FreenectSource::now_us();
  next_status_ = t_start_ + period_us_;
  TxQueue* tx = outs_.tx ? &*outs_.tx : nullptr;
  while (!g_stop) {
    // wake for the next frame, the status tick, or the next pacing tick while frames wait to be sent
    const std::int64_t deadline = tx && !tx->empty() ? std::min(next_status_, next_pump_) : next_status_;
    SourceFrame f;
    const bool got = source_.take(f, deadline);
    receive();
    if (got && !process(f)) break;
    const std::int64_t now = FreenectSource::now_us();
    if (now >= next_status_) status_tick(now);
    if (tx && !tx->empty() && now >= next_pump_) {
      tx->pump();
      next_pump_ = now + o_.tx_tick_us;
    }
    if (source_.state() == SensorState::kEnd && !source_.pending()) break;  // the dump is over and all taken
  }
}

// Sends what the queue holds (bounded: at most 50 pacing ticks).
void LiveLoop::drain() {
  for (int k = 0; outs_.tx && k < 50 && !outs_.tx->empty(); ++k) {
    outs_.tx->pump();
    std::this_thread::sleep_for(std::chrono::microseconds(o_.tx_tick_us));
  }
}

// Lets the last frame's messages out, then a last STATUS (enabled 0, sensor stopped: the bus learns of the
// stop from it, not from silence), stops the capture (within kStopUs) and prints the totals. False if the
// capture thread did not stop in time.
bool LiveLoop::finish() {
  drain();
  const bool end = source_.state() == SensorState::kEnd;
  StatusInputs last = status_inputs(FreenectSource::now_us());
  last.enabled = false;
  last.sensor = static_cast<std::uint8_t>(SensorState::kStopped);
  pub_.status(last, static_cast<double>(FreenectSource::now_us()) * 1e-6);
  drain();
  notify_.send("STOPPING=1");
  constexpr std::int64_t kStopUs = 800000;  // with the rest, well within the 1 s an orderly stop may take
  if (!source_.stop_within(kStopUs)) return false;
  const SourceStats ss = source_.stats();
  const CanTransportStats ts = outs_.transport ? outs_.transport->stats() : CanTransportStats{};
  spdlog::info(
      "{}: {} frames processed, {} delivered, {} skipped, {} dropped, {} deadline misses, {} reopens ({} "
      "after "
      "a stall); CAN: {} sent, {} queue full, {} dropped, {} received, {} malformed, {} error frames, {} "
      "bus-off",
      end ? "end of dump" : (g_stop ? "stopped" : "done"), processed_, ss.frames, ss.skipped, ss.dropped,
      misses_, ss.reopens, ss.stall_reopens, ts.sent, ts.queue_full, ts.dropped, ts.received,
      can_in_.stats().malformed, ts.error_frames, ts.bus_off);
  return true;
}

}  // namespace

int run_live(const RunOptions& cli) {
  Config cfg;
  RunOptions o;
  std::optional<Pose2D> pose;
  std::string err;
  if ((!cli.config.empty() && !load_config_file(cli.config, cfg, err)) ||
      !resolve_options(cli, cfg, o, pose, err)) {
    spdlog::error("{}", err);
    return 2;
  }
  set_log_level(cli.log_level.value_or(cfg.run.log_level));
  spdlog::debug("vector kernels: {}", simd::active_kernels());
  FramePublisher pub(cfg.can);
  LiveOutputs outs;
  if (!outs.open(o, pub, err)) {
    spdlog::error("{}", err);
    return 2;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  LiveLoop loop(cfg, o, pose, pub, outs);
  apply_mlock(o);
  loop.run();
  if (!loop.finish()) {
    // a libfreenect call that never returns (a control transfer has no timeout): exit without the join, the
    // device left to the kernel, rather than outlive the unit's stop timeout
    spdlog::error("the capture thread did not stop within 0.8 s (libfreenect blocked): exiting without it");
    outs.close();  // the JSON Lines and the candump log written so far
    flush_logging();
    std::_Exit(1);
  }
  const bool written = outs.close();
  flush_logging();  // what the queue holds, and how many messages it dropped
  return written ? 0 : 1;
}

}  // namespace kp
