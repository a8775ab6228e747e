// The recording loop: frames taken from the capture and handed to the recorder, which never makes it wait.
#include "kp/record_loop.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <csignal>

#include "kp/config.hpp"
#include "kp/dump_recorder.hpp"
#include "kp/freenect_source.hpp"
#include "kp/progress.hpp"

namespace kp {

namespace {

volatile std::sig_atomic_t g_record_stop = 0;
void on_record_signal(int) {
  g_record_stop = 1;
}

constexpr std::uint64_t kUnlimitedCheckFrames = 300;  // without a limit, at least 10 s must fit

}  // namespace

int run_record(const RecordOptions& o) {
  Config cfg;
  std::string err;
  if (!o.config.empty() && !load_config_file(o.config, cfg, err)) {
    spdlog::error("{}", err);
    return 2;
  }
  set_log_level(o.log_level.value_or(cfg.run.log_level));
  const auto limit =
      static_cast<std::uint64_t>(o.frames > 0 ? o.frames : (o.seconds > 0 ? std::ceil(o.seconds * 30.0) : 0));
  DumpRecorder rec(32);  // 20 MB: about a second of frames while the card is slow
  if (!check_record_target(o.out_dir, limit ? limit : kUnlimitedCheckFrames, err) ||
      !rec.open(o.out_dir, err)) {
    spdlog::error("{}", err);
    return 2;
  }
  std::signal(SIGINT, on_record_signal);
  std::signal(SIGTERM, on_record_signal);
  FreenectSource source({static_cast<std::int64_t>(cfg.run.stall_reopen_s * 1e6),
                         {cfg.run.capture_fifo_priority, cfg.run.capture_cpu},
                         FreenectSource::replaying_dump()});
  source.start();
  Progress progress("record", "frames", limit);  // (on a terminal only)
  std::uint64_t taken = 0;
  std::int64_t first_us = -1;
  Clock& clock = steady_clock();
  const std::int64_t system_us = system_offset_us(clock);  // (the capture's arrivals are on the steady clock)
  while (!g_record_stop && (!limit || taken < limit) && !rec.failed()) {
    SourceFrame f;
    if (!source.take(f, clock.now_us() + 100000)) {
      if (source.state() == SensorState::kEnd && !source.pending()) break;
      continue;
    }
    if (first_us < 0) first_us = f.arrival_us;
    if (o.seconds > 0 && static_cast<double>(f.arrival_us - first_us) * 1e-6 >= o.seconds) break;
    const std::optional<AccelSample> accel =
        f.accel ? std::optional<AccelSample>(AccelSample::from_g(*f.accel)) : std::nullopt;
    rec.push(f.raw, static_cast<double>(f.arrival_us + system_us) * 1e-6, f.device_timestamp,
             accel);  // (full: dropped, counted)
    ++taken;
    progress.step();
  }
  progress.finish();
  const bool stopped = source.stop_within(800000);
  const bool written = rec.finish(err);
  const RecorderStats s = rec.stats();
  if (!written) spdlog::error("{}: the recording stops; the dump holds what was written", err);
  spdlog::info(
      "recorded {} frames to {} ({:.1f} MB; {} dropped: the disk did not keep up; {} lost to a disk error)",
      s.written, o.out_dir, static_cast<double>(s.bytes) / 1e6, s.dropped, s.lost);
  if (!stopped) spdlog::warn("the capture thread did not stop within 0.8 s (libfreenect blocked)");
  flush_logging();
  return written ? 0 : 1;
}

}  // namespace kp
