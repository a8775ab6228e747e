// The fixed-rate loop: frames processed as they arrive (the newest wins), status published on a timer even
// when frames stop, deadline misses counted; nothing here waits on I/O except the bounded wait for the next
// frame.
#include "kp/run_loop.hpp"

#include <fmt/format.h>
#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <thread>
#include <vector>

#include "kp/can_encoder.hpp"
#include "kp/can_input.hpp"
#include "kp/can_log.hpp"
#include "kp/can_transport.hpp"
#include "kp/config.hpp"
#include "kp/freenect_source.hpp"
#include "kp/json_output.hpp"
#include "kp/pipeline.hpp"
#include "kp/pose_log.hpp"
#include "kp/sd_notify.hpp"

namespace kp {

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

using File = std::unique_ptr<std::FILE, int (*)(std::FILE*)>;
File open_out(const std::string& path) {
  return File(path.empty() ? nullptr : std::fopen(path.c_str(), "w"), &std::fclose);
}

// Optional real-time settings; each one refused by the system is reported and the loop runs without it.
void apply_realtime(const RunOptions& o) {
  if (o.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(o.cpu, &set);
    if (sched_setaffinity(0, sizeof set, &set) != 0)
      fmt::print(stderr, "kinect-perception: CPU affinity {} refused: {}\n", o.cpu, std::strerror(errno));
  }
  if (o.mlock && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
    fmt::print(stderr,
               "kinect-perception: mlockall refused: {} (raise LimitMEMLOCK= or run with CAP_IPC_LOCK)\n",
               std::strerror(errno));
  if (o.fifo_priority > 0) {
    sched_param p{};
    p.sched_priority = o.fifo_priority;
    if (sched_setscheduler(0, SCHED_FIFO, &p) != 0)
      fmt::print(stderr,
                 "kinect-perception: SCHED_FIFO priority {} refused: {} (needs CAP_SYS_NICE or "
                 "CPUSchedulingPolicy=fifo in the unit; kernels with RT_GROUP_SCHED need a runtime budget)\n",
                 o.fifo_priority, std::strerror(errno));
  }
}

}  // namespace

int run_live(const RunOptions& cli) {
  Config cfg;
  std::string err;
  if (!cli.config.empty() && !load_config_file(cli.config, cfg, err)) {
    fmt::print(stderr, "kinect-perception: {}\n", err);
    return 2;
  }
  RunOptions o = cli;  // the command line over the config's [run] section
  if (o.can.empty()) o.can = cfg.run.can_interface;
  if (o.rate_hz <= 0.0) o.rate_hz = cfg.run.rate_hz;
  if (o.fifo_priority < 0) o.fifo_priority = cfg.run.fifo_priority;
  o.mlock = o.mlock || cfg.run.mlock;
  if (o.cpu < -1) o.cpu = cfg.run.cpu;
  if (o.tx_burst <= 0) o.tx_burst = cfg.run.tx_burst;
  if (!o.can.empty() && !o.can_log.empty()) {
    fmt::print(stderr, "kinect-perception: --can-log and a CAN interface ({}) exclude each other\n", o.can);
    return 2;
  }
  std::optional<Pose2D> pose;
  if (!o.pose.empty()) {
    Pose2D p;
    if (!parse_pose_arg(o.pose, p, err)) {
      fmt::print(stderr, "kinect-perception: {}\n", err);
      return 2;
    }
    pose = p;
  }
  File out = open_out(o.out), can_file = open_out(o.can_log);
  if ((!o.out.empty() && !out) || (!o.can_log.empty() && !can_file)) {
    fmt::print(stderr, "kinect-perception: cannot write {}\n", !out && !o.out.empty() ? o.out : o.can_log);
    return 2;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  Pipeline pipeline(cfg);
  const CanEncoder encoder(cfg.can);
  std::unique_ptr<CanTransport> transport;
  if (!o.can.empty()) {
    auto sc = std::make_unique<SocketCanTransport>();
    if (!sc->open(o.can, encoder.base(), err)) {
      fmt::print(stderr, "kinect-perception: {}\n", err);
      return 2;
    }
    transport = std::move(sc);
  } else if (can_file) {
    transport = std::make_unique<LogCanTransport>(can_file.get(), "can0");
  }
  std::optional<TxQueue> tx;
  if (transport) tx.emplace(*transport, o.tx_burst);
  CanInput can_in(encoder.base(), PoseInputConfig{});
  std::vector<kp_can_frame> frames(kMaxCanFramesPerFrame);
  fmt::memory_buffer line;
  line.reserve(64 * 1024);

  apply_realtime(o);
  SdNotifier notify;
  FreenectSource source;
  source.start();
  notify.send("READY=1");
  const auto period_us = static_cast<std::int64_t>(1e6 / o.rate_hz);
  const std::int64_t t_start = FreenectSource::now_us();
  std::int64_t next_status = t_start + period_us, next_pump = t_start;
  std::uint64_t processed = 0, misses = 0, last_processed = 0;
  std::int64_t last_rate_t = t_start;
  std::uint16_t last_latency_100us = 0;
  std::uint32_t errors_at_last_status = 0;
  double rate_hz = 0.0;
  bool floor_fitted = false, pose_used = false, blind = false;
  while (!g_stop) {
    // wake for the next frame, the status tick, or the next pacing tick while frames wait to be sent
    const std::int64_t deadline = tx && !tx->empty() ? std::min(next_status, next_pump) : next_status;
    SourceFrame f;
    const bool got = source.take(f, deadline);
    if (transport) {  // poses and commands from the motion controller, stamped by the kernel on receipt
      kp_can_frame in;
      std::int64_t t_in = 0;
      while (transport->receive(in, t_in)) can_in.feed(in, t_in);
      if (can_in.take_reset_request()) {
        misses = 0;
        transport->stats() = {};
      }
      source.identify_until(can_in.identify_until_us());
    }
    if (got) {
      const std::optional<Pose2D> frame_pose = pose ? pose : can_in.pose_at(f.arrival_us);
      pose_used = frame_pose.has_value();
      const FrameResult& r = pipeline.process(f.raw, f.device_timestamp, frame_pose);
      const std::int64_t done = FreenectSource::now_us();
      const std::int64_t latency = done - f.arrival_us;
      if (latency > period_us) ++misses;
      floor_fitted = r.floor.fitted;
      blind = r.filter.valid_depth < static_cast<std::uint32_t>((1.0 - cfg.run.blind_fraction) * kPixels);
      last_latency_100us = can_u16(static_cast<double>(latency) / 100.0);
      if (out) {
        line.clear();
        append_frame_json(line, static_cast<std::uint32_t>(processed), r);
        line.push_back('\n');
        std::fwrite(line.data(), 1, line.size(), out.get());
      }
      if (tx) {
        CanFrameInfo info;
        info.sequence = static_cast<std::uint8_t>(processed);
        info.latency_100us = last_latency_100us;
        info.capture_ms = static_cast<std::uint16_t>(((f.arrival_us - t_start) / 1000) & 0xFFFF);
        info.enabled = can_in.enabled();
        info.blind = blind;
        const std::size_t n = encoder.encode_frame(r, info, frames);
        tx->flush();  // the previous frame's messages first, as far as the controller takes them
        tx->set_frame(frames.data(), n);
        tx->pump();
        next_pump = FreenectSource::now_us() + o.tx_tick_us;
      }
      if (o.summary) {
        fmt::print(stderr, "frame {}: {} detections, {} us in the pipeline, {} us since arrival\n", processed,
                   r.count, r.timing.total_us, latency);
      }
      ++processed;
      if (o.max_frames > 0 && processed >= static_cast<std::uint64_t>(o.max_frames)) break;
    }
    const std::int64_t now = FreenectSource::now_us();
    if (now >= next_status) {  // the status goes out every cycle, frames or not
      if (now - last_rate_t >= 1000000) {
        rate_hz =
            static_cast<double>(processed - last_processed) * 1e6 / static_cast<double>(now - last_rate_t);
        last_processed = processed;
        last_rate_t = now;
      }
      const SourceStats ss = source.stats();
      const CanTransportStats ts = transport ? transport->stats() : CanTransportStats{};
      const std::uint32_t errors = ts.queue_full + ts.dropped + ts.error_frames;
      StatusInputs si;
      si.enabled = can_in.enabled();
      si.pose = pose_used;
      si.floor_fitted = floor_fitted;
      si.blind = blind;
      si.bus_error = ts.error_frames != errors_at_last_status;
      errors_at_last_status = ts.error_frames;
      si.sensor = static_cast<std::uint8_t>(source.state());
      si.rate_hz = rate_hz;
      si.latency_us = last_latency_100us * 100.0;
      si.dropped_frames = ss.dropped + ss.skipped;
      si.deadline_misses = misses;
      si.can_errors = errors;
      si.pitch_deg = ss.accel_valid ? ss.accel_pitch_deg : cfg.mount.pitch_deg;
      const kp_can_status st = status_message(si);
      if (tx) {
        tx->set_status(encoder.encode_status(st));
        tx->pump();
        next_pump = now + o.tx_tick_us;
      }
      notify.watchdog(now);  // alive as long as the loop cycles, Kinect or not
      next_status += period_us;
      if (next_status < now) next_status = now + period_us;
    }
    if (tx && !tx->empty() && now >= next_pump) {
      tx->pump();
      next_pump = now + o.tx_tick_us;
    }
    if (source.state() == SensorState::kEnd && !source.pending()) break;  // the dump is over and all taken
  }
  if (tx) {  // let the last frame's messages out (bounded: at most a few ticks)
    for (int k = 0; k < 50 && !tx->empty(); ++k) {
      tx->pump();
      std::this_thread::sleep_for(std::chrono::microseconds(o.tx_tick_us));
    }
  }
  notify.send("STOPPING=1");
  const bool end = source.state() == SensorState::kEnd;
  source.stop();
  const SourceStats ss = source.stats();
  const CanTransportStats ts = transport ? transport->stats() : CanTransportStats{};
  fmt::print(
      stderr,
      "kinect-perception: {}: {} frames processed, {} delivered, {} skipped, {} dropped, {} deadline misses; "
      "CAN: {} sent, {} queue full, {} dropped, {} received, {} malformed, {} error frames, {} bus-off\n",
      end ? "end of dump" : (g_stop ? "stopped" : "done"), processed, ss.frames, ss.skipped, ss.dropped,
      misses, ts.sent, ts.queue_full, ts.dropped, ts.received, can_in.stats().malformed, ts.error_frames,
      ts.bus_off);
  return 0;
}

}  // namespace kp
