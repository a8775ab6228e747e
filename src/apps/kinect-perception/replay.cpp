// The replay: inputs (config, poses, dump) read first, every frame published through the FramePublisher.
#include "replay.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "kp/can_input.hpp"
#include "kp/can_log.hpp"
#include "kp/capture_clock.hpp"
#include "kp/config.hpp"
#include "kp/dump_reader.hpp"
#include "kp/pipeline.hpp"
#include "kp/pose_log.hpp"
#include "kp/progress.hpp"
#include "kp/publisher.hpp"
#include "kp/report_writer.hpp"
#include "kp/simd.hpp"
#include "kp/station_output.hpp"

namespace kp {

namespace {

using File = std::unique_ptr<std::FILE, int (*)(std::FILE*)>;

// Reads a candump -L log; false with a message naming the line on the first malformed one.
bool read_can_log(const std::string& path, std::vector<CanLogEntry>& out, std::string& error) {
  const File f(std::fopen(path.c_str(), "r"), &std::fclose);
  if (!f) {
    error = fmt::format("cannot open {}", path);
    return false;
  }
  char buf[512];
  for (int line = 1; std::fgets(buf, sizeof buf, f.get()); ++line) {
    std::string_view l(buf);
    while (!l.empty() && (l.back() == '\n' || l.back() == '\r')) l.remove_suffix(1);
    if (l.empty()) continue;
    CanLogEntry e;
    std::string why;
    if (!parse_can_log_line(l, e, why)) {
      error = fmt::format("{}:{}: {}", path, line, why);
      return false;
    }
    out.push_back(e);
  }
  return true;
}

// Where a frame's pose comes from: none, a fixed one, a pose log, or the controller's CAN frames.
class ReplayPoses {
 public:
  bool load(const ReplayArgs& a, const Config& cfg, std::string& error) {
    can_input_.emplace(static_cast<std::uint32_t>(cfg.can.base_id), PoseInputConfig{});
    clock_.emplace(static_cast<std::int64_t>(cfg.run.exposure_to_arrival_ms * 1000.0));
    Pose2D p;
    if (!a.pose.empty() && !parse_pose_arg(a.pose, p, error)) return false;
    if (!a.pose.empty()) fixed_ = p;
    if (a.station) fixed_ = station_pose(cfg.station);
    use_log_ = !a.pose_log.empty();
    if (use_log_ && !log_.load(a.pose_log, error)) return false;
    use_can_ = !a.can_in.empty();
    if (use_can_ && !read_can_log(a.can_in, can_, error)) {
      error = "--can-in: " + error;
      return false;
    }
    return true;
  }

  // The pose at a frame's exposure (its host time is the arrival the recorder stamped, less the exposure to
  // arrival time, smoothed over the device timestamps): every CAN frame received up to the arrival is fed
  // first.
  std::optional<Pose2D> at(const DumpEntry& e, std::int64_t device_t) {
    const auto arrival_us = static_cast<std::int64_t>(std::llround(e.host_time_s * 1e6));
    const std::int64_t exposure_us = clock_->exposure_us(e.device_timestamp, arrival_us);
    for (; next_ < can_.size() && can_[next_].time_s <= e.host_time_s; ++next_)
      can_input_->feed(can_[next_].frame, static_cast<std::int64_t>(std::llround(can_[next_].time_s * 1e6)));
    if (use_can_) return can_input_->pose_at(exposure_us);
    if (use_log_) return log_.at(device_t);
    return fixed_;
  }

 private:
  std::optional<Pose2D> fixed_;
  PoseLog log_;
  std::vector<CanLogEntry> can_;
  std::optional<CanInput> can_input_;
  std::optional<CaptureClock> clock_;
  std::size_t next_ = 0;
  bool use_log_ = false, use_can_ = false;
};

// The output files and their sinks, wired into a publisher (replay writes as it goes, on one thread). The
// station mode writes its robots (JSON Lines and a CSV) instead of the detections.
struct ReplayOutputs {
  LineFile out, can_file, csv_file;
  std::optional<JsonLinesSink> json;
  std::optional<StationJsonSink> station;
  std::optional<StationCsvSink> csv;
  std::optional<CandumpSink> candump;
  std::optional<SummarySink> summary;

  bool open(const ReplayArgs& a, FramePublisher& pub, std::string& error) {
    if (a.out.empty()) {
      out.use_stdout();
    } else if (!out.open(a.out, error)) {
      return false;
    }
    if (!a.can_log.empty() && !can_file.open(a.can_log, error)) return false;
    if (!a.csv.empty() && !csv_file.open(a.csv, error)) return false;
    if (a.station)
      pub.add(station.emplace(out, out.name()));
    else
      pub.add(json.emplace(out, out.name()));
    if (!a.csv.empty()) pub.add(csv.emplace(csv_file, a.csv));
    if (!a.can_log.empty()) pub.add(candump.emplace(can_file, a.can_log));
    if (a.summary) pub.add(summary.emplace());
    return true;
  }
  // Closes the files; false (each error logged) if a write or a close failed.
  bool close() {
    bool ok = true;
    for (LineFile* f : {&out, &can_file, &csv_file}) {
      std::string e;
      if ((f == &out || !f->name().empty()) && !f->close(e)) {
        spdlog::error("{}", e);
        ok = false;
      }
    }
    return ok;
  }
};

// Counters of a replay, and the STATUS it would have sent.
struct ReplayCounters {
  std::uint32_t frames = 0, failed = 0, fallbacks = 0;
  std::int64_t first_t = -1;  ///< first depth frame's unwrapped device time (60 MHz ticks)
  FloorFallback last_fallback = FloorFallback::kNone;
};

// One replayed frame: its dump entry, unwrapped device time (60 MHz ticks), whether a pose was used, and
// every cluster's verdict with --debug.
struct ReplayFrame {
  const DumpEntry& e;
  std::int64_t t;
  bool pose;
  std::optional<std::span<const ClusterVerdict>> verdicts;
};

// Publishes one processed frame: STATUS, then FRAME and detections, timed from the recording.
bool publish(FramePublisher& pub, const FrameResult& r, const ReplayFrame& f, ReplayCounters& c,
             const Config& cfg) {
  if (c.first_t < 0) c.first_t = f.t;
  const double elapsed_s = static_cast<double>(f.t - c.first_t) / 60e6;
  StatusInputs si;
  si.pose = f.pose;
  si.floor_fitted = r.floor.fitted;
  si.rate_hz = c.frames > 0 && elapsed_s > 0 ? c.frames / elapsed_s : 0.0;
  si.latency_us = r.timing.total_us;
  si.dropped_frames = c.failed;
  si.pitch_deg = cfg.mount.pitch_deg;
  CanFrameInfo info;
  info.sequence = static_cast<std::uint8_t>(c.frames);
  info.latency_100us = can_u16(si.latency_us / 100.0);
  info.capture_ms = static_cast<std::uint16_t>(std::lround(elapsed_s * 1000.0) & 0xFFFF);
  const double sent = f.e.host_time_s + r.timing.total_us * 1e-6;
  const bool ok = pub.status(si, sent);
  return pub.frame(r, info, sent, r.timing.total_us, f.verdicts) && ok;
}

// Says once per change why the floor fell back to the configured mount.
void note_fallback(const FrameResult& r, ReplayCounters& c) {
  const FloorFallback f = r.floor.fitted ? FloorFallback::kNone : r.floor.fallback;
  if (!r.floor.fitted) {
    ++c.fallbacks;
    if (f != c.last_fallback)
      spdlog::warn("frame {}: using the configured mount for the floor: {}", c.frames, fallback_text(f));
  }
  c.last_fallback = f;
}

}  // namespace

int run_replay(const ReplayArgs& a) {
  Config cfg;
  std::string err;
  ReplayPoses poses;
  if ((!a.config.empty() && !load_config_file(a.config, cfg, err)) || !poses.load(a, cfg, err)) {
    spdlog::error("{}", err);
    return kExitArgs;
  }
  if (a.station) cfg = station_pipeline_config(cfg);
  set_log_level(a.log_level.value_or(cfg.run.log_level));
  DumpReader dump;
  if (!dump.open(a.dump_dir, err)) {
    spdlog::error("{}", err);
    return kExitDump;
  }
  FramePublisher pub(cfg.can);
  ReplayOutputs outputs;
  if (!outputs.open(a, pub, err)) {
    spdlog::error("{}", err);
    return kExitArgs;
  }
  Pipeline pipeline(cfg);
  ReportWriter report;
  if (!a.report.empty() && !report.open(a.report, a.report_every, err)) {
    spdlog::error("{}", err);
    return kExitArgs;
  }
  std::vector<std::uint16_t> raw(kPixels);
  TimestampUnwrapper unwrap;
  ReplayCounters c;
  bool write_failed = false;
  std::uint64_t depth_frames = 0;
  for (const DumpEntry& e : dump.entries()) depth_frames += e.kind == DumpEntry::Kind::kDepth ? 1 : 0;
  Progress progress("replay", "frames", depth_frames);  // (on a terminal only)
  for (std::size_t k = 0; k < dump.entries().size(); ++k) {
    const DumpEntry& e = dump.entries()[k];
    if (e.kind != DumpEntry::Kind::kDepth) continue;  // accelerometer files go with their frame; RGB: unused
    progress.step();
    const std::int64_t t = unwrap.unwrap(e.device_timestamp);
    bool ok = true;
    if (!DumpReader::read_depth(e, raw.data(), err)) {
      spdlog::warn("{} (frame {} skipped)", err, c.frames);
      ok = pub.unreadable(e.device_timestamp, err);
      ++c.failed;
    } else {
      const std::optional<Pose2D> pose = poses.at(e, t);
      std::optional<AccelG> accel;
      if (!dump.read_accel_for(k, accel, err))
        spdlog::warn("{} (frame {} goes on without it)", err, c.frames);
      const FrameResult& r = pipeline.process(raw.data(), e.device_timestamp, pose, accel);
      note_fallback(r, c);
      std::optional<std::span<const ClusterVerdict>> verdicts;
      if (a.debug) verdicts = pipeline.classifier().verdicts();
      ok = publish(pub, r, {e, t, pose.has_value(), verdicts}, c, cfg);
      if (!a.report.empty() && !report.frame(c.frames, raw.data(), pipeline, r, err)) {
        spdlog::error("{}", err);
        write_failed = true;
      }
    }
    if (!ok && !write_failed)
      spdlog::error("cannot write {}: the replay goes on, the exit status will be 1", pub.failed());
    write_failed = write_failed || !ok;
    ++c.frames;
  }
  progress.finish();
  if (!a.report.empty() && !report.close("kinect-perception replay " + a.dump_dir, err)) {
    spdlog::error("{}", err);
    write_failed = true;
  }
  const bool closed = outputs.close();
  spdlog::info("replayed {} depth frames from {} ({} unreadable, {} on the configured floor; {} kernels)",
               c.frames, a.dump_dir, c.failed, c.fallbacks, simd::active_kernels());
  return c.failed || write_failed || !closed ? kExitDump : kExitOk;
}

}  // namespace kp
