// The fixed-rate loop: frames processed as they arrive (the newest wins), status published on a timer even when
// frames stop, deadline misses counted; nothing here waits on I/O except the bounded wait for the next frame.
#include "kp/run_loop.hpp"

#include <csignal>
#include <cstdio>
#include <ctime>
#include <memory>
#include <optional>
#include <vector>

#include <fmt/format.h>

#include "kp/can_encoder.hpp"
#include "kp/can_log.hpp"
#include "kp/config.hpp"
#include "kp/freenect_source.hpp"
#include "kp/json_output.hpp"
#include "kp/pipeline.hpp"
#include "kp/pose_log.hpp"

namespace kp {

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

double wall_s() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + ts.tv_nsec * 1e-9;
}

using File = std::unique_ptr<std::FILE, int (*)(std::FILE*)>;
File open_out(const std::string& path) {
  return File(path.empty() ? nullptr : std::fopen(path.c_str(), "w"), &std::fclose);
}

}  // namespace

int run_live(const RunOptions& o) {
  Config cfg;
  std::string err;
  if (!o.config.empty() && !load_config_file(o.config, cfg, err)) {
    fmt::print(stderr, "kinect-perception: {}\n", err);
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
  CanLogWriter can_log(can_file.get(), "can0");
  std::vector<kp_can_frame> frames(kMaxCanFramesPerFrame);
  fmt::memory_buffer line;
  line.reserve(64 * 1024);

  FreenectSource source;
  source.start();
  const auto period_us = static_cast<std::int64_t>(1e6 / o.rate_hz);
  const std::int64_t t_start = FreenectSource::now_us();
  std::int64_t next_status = t_start + period_us;
  std::uint64_t processed = 0, misses = 0, last_processed = 0;
  std::int64_t last_rate_t = t_start;
  std::uint16_t last_latency_100us = 0;
  double rate_hz = 0.0;
  bool floor_fitted = false;
  while (!g_stop) {
    SourceFrame f;
    if (source.take(f, next_status)) {
      const FrameResult& r = pipeline.process(f.raw, f.device_timestamp, pose);
      const std::int64_t done = FreenectSource::now_us();
      const std::int64_t latency = done - f.arrival_us;
      if (latency > period_us) ++misses;
      floor_fitted = r.floor.fitted;
      last_latency_100us = can_u16(static_cast<double>(latency) / 100.0);
      if (out) {
        line.clear();
        append_frame_json(line, static_cast<std::uint32_t>(processed), r);
        line.push_back('\n');
        std::fwrite(line.data(), 1, line.size(), out.get());
      }
      if (can_file) {
        CanFrameInfo info;
        info.sequence = static_cast<std::uint8_t>(processed);
        info.latency_100us = last_latency_100us;
        info.capture_ms = static_cast<std::uint16_t>(((f.arrival_us - t_start) / 1000) & 0xFFFF);
        const std::size_t n = encoder.encode_frame(r, info, frames);
        const double now = wall_s();
        for (std::size_t k = 0; k < n; ++k) can_log.write(frames[k], now);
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
        rate_hz = static_cast<double>(processed - last_processed) * 1e6 / static_cast<double>(now - last_rate_t);
        last_processed = processed;
        last_rate_t = now;
      }
      const SourceStats ss = source.stats();
      kp_can_status st{};
      st.flags = static_cast<std::uint8_t>(KP_CAN_FLAG_ENABLED | (pose ? KP_CAN_FLAG_POSE : 0u) |
                                           (floor_fitted ? KP_CAN_FLAG_FLOOR : 0u));
      st.sensor = static_cast<std::uint8_t>(source.state());
      st.rate_half_hz = can_u8(2.0 * rate_hz);
      st.latency_100us = last_latency_100us;
      st.dropped_frames = static_cast<std::uint8_t>(ss.dropped + ss.skipped);
      st.deadline_misses = static_cast<std::uint8_t>(misses);
      const double pitch = ss.accel_valid ? ss.accel_pitch_deg : cfg.mount.pitch_deg;
      st.pitch_quarter_deg = static_cast<std::int8_t>(std::clamp(std::lround(pitch * 4.0), -128l, 127l));
      if (can_file) can_log.write(encoder.encode_status(st), wall_s());
      next_status += period_us;
      if (next_status < now) next_status = now + period_us;
    }
    if (source.state() == SensorState::kEnd) {
      SourceFrame last;
      if (!source.take(last, 0)) break;  // nothing left: the dump is over
    }
  }
  const bool end = source.state() == SensorState::kEnd;
  source.stop();
  const SourceStats ss = source.stats();
  fmt::print(stderr,
             "kinect-perception: {}: {} frames processed, {} delivered, {} skipped, {} dropped, {} deadline misses\n",
             end ? "end of dump" : (g_stop ? "stopped" : "done"), processed, ss.frames, ss.skipped, ss.dropped,
             misses);
  return 0;
}

}  // namespace kp
