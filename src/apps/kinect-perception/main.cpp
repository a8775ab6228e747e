// kinect-perception, the robot's executable: run, replay, calibrate, config and can-dbc.
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "kp/calibrate_dump.hpp"
#include "kp/can_encoder.hpp"
#include "kp/can_input.hpp"
#include "kp/can_log.hpp"
#include "kp/config.hpp"
#include "kp/dump_reader.hpp"
#include "kp/json_output.hpp"
#include "kp/pipeline.hpp"
#include "kp/pose_log.hpp"
#include "kp/run_loop.hpp"
#include "kp/truth.hpp"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitDump = 1;  // unreadable dump
constexpr int kExitArgs = 2;  // bad arguments or config

struct ReplayArgs {
  std::string dump_dir;
  std::string config;
  std::string pose;
  std::string pose_log;
  std::string out;
  bool debug = false;
  bool summary = false;
  std::string can_log;
  std::string can_in;
};

// Reads a candump -L log; false with a message naming the line on the first malformed one.
bool read_can_log(const std::string& path, std::vector<kp::CanLogEntry>& out, std::string& error) {
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (!f) {
    error = fmt::format("cannot open {}", path);
    return false;
  }
  char buf[512];
  int line = 0;
  bool ok = true;
  while (ok && std::fgets(buf, sizeof buf, f)) {
    ++line;
    std::string_view l(buf);
    while (!l.empty() && (l.back() == '\n' || l.back() == '\r')) l.remove_suffix(1);
    if (l.empty()) continue;
    kp::CanLogEntry e;
    std::string why;
    if (!kp::parse_can_log_line(l, e, why)) {
      error = fmt::format("{}:{}: {}", path, line, why);
      ok = false;
    } else {
      out.push_back(e);
    }
  }
  std::fclose(f);
  return ok;
}

// One human-readable line per frame, for the demo and for watching a replay.
void print_summary(std::uint32_t frame, const kp::FrameResult& r) {
  fmt::memory_buffer b;
  auto it = std::back_inserter(b);
  fmt::format_to(it, "frame {}: {} detections in {} us:", frame, r.count, r.timing.total_us);
  for (const kp::Detection& d : r.view()) {
    fmt::format_to(it, " {}@({:.0f},{:.0f})", kp::class_name(d.cls),
                   d.has_field ? d.field_x_mm : d.robot_x_mm, d.has_field ? d.field_y_mm : d.robot_y_mm);
  }
  b.push_back('\n');
  std::fwrite(b.data(), 1, b.size(), stderr);
}

int run_replay(const ReplayArgs& a) {
  kp::Config cfg;
  std::string err;
  if (!a.config.empty() && !kp::load_config_file(a.config, cfg, err)) {
    fmt::print(stderr, "kinect-perception: {}\n", err);
    return kExitArgs;
  }
  std::optional<kp::Pose2D> fixed_pose;
  kp::PoseLog log;
  if (!a.pose.empty()) {
    kp::Pose2D p;
    if (!kp::parse_pose_arg(a.pose, p, err)) {
      fmt::print(stderr, "kinect-perception: {}\n", err);
      return kExitArgs;
    }
    fixed_pose = p;
  }
  if (!a.pose_log.empty() && !log.load(a.pose_log, err)) {
    fmt::print(stderr, "kinect-perception: {}\n", err);
    return kExitArgs;
  }
  std::vector<kp::CanLogEntry> can_in;
  if (!a.can_in.empty() && !read_can_log(a.can_in, can_in, err)) {
    fmt::print(stderr, "kinect-perception: --can-in: {}\n", err);
    return kExitArgs;
  }
  kp::CanInput can_input(static_cast<std::uint32_t>(cfg.can.base_id), kp::PoseInputConfig{});
  std::size_t can_next = 0;
  kp::DumpReader dump;
  if (!dump.open(a.dump_dir, err)) {
    fmt::print(stderr, "kinect-perception: {}\n", err);
    return kExitDump;
  }
  std::FILE* out = stdout;
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(nullptr, &std::fclose);
  if (!a.out.empty()) {
    file.reset(std::fopen(a.out.c_str(), "w"));
    if (!file) {
      fmt::print(stderr, "kinect-perception: cannot write {}\n", a.out);
      return kExitArgs;
    }
    out = file.get();
  }

  std::unique_ptr<std::FILE, int (*)(std::FILE*)> can_file(nullptr, &std::fclose);
  if (!a.can_log.empty()) {
    can_file.reset(std::fopen(a.can_log.c_str(), "w"));
    if (!can_file) {
      fmt::print(stderr, "kinect-perception: cannot write {}\n", a.can_log);
      return kExitArgs;
    }
  }
  kp::CanLogWriter can_log(can_file.get(), "can0");
  const kp::CanEncoder encoder(cfg.can);
  std::vector<kp_can_frame> can_frames(kp::kMaxCanFramesPerFrame);
  std::int64_t first_t = -1;

  kp::Pipeline pipeline(cfg);
  std::vector<std::uint16_t> raw(kp::kPixels);
  fmt::memory_buffer line;
  line.reserve(64 * 1024);
  kp::TimestampUnwrapper unwrap;
  std::uint32_t frame = 0, failed = 0, fallbacks = 0;
  const char* last_fallback = "";
  for (const kp::DumpEntry& e : dump.entries()) {
    if (e.kind != kp::DumpEntry::Kind::kDepth)
      continue;  // accelerometer and RGB files: validated, not used yet
    line.clear();
    const std::int64_t t = unwrap.unwrap(e.device_timestamp);
    if (!kp::DumpReader::read_depth(e, raw.data(), err)) {
      fmt::print(stderr, "kinect-perception: {} (frame {} skipped)\n", err, frame);
      kp::append_error_json(line, frame, e.device_timestamp, err);
      ++failed;
    } else {
      // poses from the motion controller's CAN log: every frame received up to this capture time
      const auto capture_us = static_cast<std::int64_t>(std::llround(e.host_time_s * 1e6));
      while (can_next < can_in.size() && can_in[can_next].time_s <= e.host_time_s) {
        can_input.feed(can_in[can_next].frame,
                       static_cast<std::int64_t>(std::llround(can_in[can_next].time_s * 1e6)));
        ++can_next;
      }
      std::optional<kp::Pose2D> pose = fixed_pose;
      if (!a.pose_log.empty()) pose = log.at(t);
      if (!a.can_in.empty()) pose = can_input.pose_at(capture_us);
      const kp::FrameResult& r = pipeline.process(raw.data(), e.device_timestamp, pose);
      if (!r.floor.fitted) {
        ++fallbacks;
        if (r.floor.fallback_reason != last_fallback)
          fmt::print(stderr, "kinect-perception: frame {}: using the configured mount for the floor: {}\n",
                     frame, r.floor.fallback_reason);
        last_fallback = r.floor.fallback_reason;
      } else {
        last_fallback = "";
      }
      kp::append_frame_json(line, frame, r);
      if (can_file) {  // the frames the robot would send for this frame, timed from the recording
        if (first_t < 0) first_t = t;
        const double elapsed_s = static_cast<double>(t - first_t) / 60e6;
        kp::StatusInputs si;
        si.pose = pose.has_value();
        si.floor_fitted = r.floor.fitted;
        si.rate_hz = frame > 0 && elapsed_s > 0 ? frame / elapsed_s : 0.0;
        si.latency_us = r.timing.total_us;
        si.dropped_frames = failed;
        si.pitch_deg = cfg.mount.pitch_deg;
        const kp_can_status st = kp::status_message(si);
        kp::CanFrameInfo info;
        info.sequence = static_cast<std::uint8_t>(frame);
        info.latency_100us = st.latency_100us;
        info.capture_ms = static_cast<std::uint16_t>(std::lround(elapsed_s * 1000.0) & 0xFFFF);
        const double sent = e.host_time_s + r.timing.total_us * 1e-6;
        bool ok = can_log.write(encoder.encode_status(st), sent);
        const std::size_t n = encoder.encode_frame(r, info, can_frames);
        for (std::size_t k = 0; k < n; ++k)
          ok = can_log.write(can_frames[k], sent + 1e-6 * static_cast<double>(k + 1)) && ok;
        if (!ok) {
          fmt::print(stderr, "kinect-perception: cannot write {}\n", a.can_log);
          return kExitArgs;
        }
      }
      if (a.summary) print_summary(frame, r);
      if (a.debug) {  // reopen the object to add every cluster's verdict
        line.resize(line.size() - 1);
        kp::append_verdicts_json(line, pipeline.classifier().verdicts());
        line.push_back('}');
      }
    }
    line.push_back('\n');
    std::fwrite(line.data(), 1, line.size(), out);
    ++frame;
  }
  std::fflush(out);
  fmt::print(
      stderr,
      "kinect-perception: replayed {} depth frames from {} ({} unreadable, {} on the configured floor)\n",
      frame, a.dump_dir, failed, fallbacks);
  return failed ? kExitDump : kExitOk;
}

struct CalibrateArgs {
  std::string dump_dir, known, pose, config, out;
};

// kinect-perception calibrate: the device constants from a dump of elements at known spots.
int run_calibrate(const CalibrateArgs& a) {
  kp::Config cfg;
  std::string err;
  if (!a.config.empty() && !kp::load_config_file(a.config, cfg, err)) {
    fmt::print(stderr, "kinect-perception: {}\n", err);
    return kExitArgs;
  }
  const std::string known = a.known.empty() ? a.dump_dir + "/truth.toml" : a.known;
  kp::Truth truth;
  if (!kp::read_truth(known, truth, err)) {
    fmt::print(stderr, "kinect-perception: {}\n", err);
    return kExitArgs;
  }
  kp::Pose2D pose = truth.reported_pose;
  if (!a.pose.empty() && !kp::parse_pose_arg(a.pose, pose, err)) {
    fmt::print(stderr, "kinect-perception: {}\n", err);
    return kExitArgs;
  }
  kp::DumpCalibration cal;
  if (!kp::calibrate_from_dump(a.dump_dir, truth.objects, pose, cfg, cal, err)) {
    fmt::print(stderr, "kinect-perception: {}\n", err);
    return kExitDump;
  }
  fmt::print(
      stderr,
      "kinect-perception: calibrate: {} frames, {} detections matched to the {} known elements ahead\n",
      cal.frames, cal.matched, cal.known);
  if (!cal.fit.ok) {
    fmt::print(stderr, "kinect-perception: calibration failed: {}\n", cal.fit.error);
    return kExitDump;
  }
  const kp::DeviceConstants& d = cal.fit.device;
  fmt::print(
      stderr,
      "kinect-perception: depth error (RMS) {:.1f} -> {:.1f} mm, across the line of sight {:.1f} -> {:.1f} "
      "mm; "
      "offset {:+.2f} raw, scale {:+.2f} %, focal {:+.2f} %, principal point column {:+.1f} px (robot placed "
      "{:+.1f} mm sideways of the pose)\n",
      cal.fit.range_rms_before_mm, cal.fit.range_rms_after_mm, cal.fit.lateral_rms_before_mm,
      cal.fit.lateral_rms_after_mm, d.depth_offset_raw - cfg.device.depth_offset_raw,
      100.0 * (d.depth_scale_cm / cfg.device.depth_scale_cm - 1.0),
      100.0 * (d.focal_px / cfg.device.focal_px - 1.0), d.cx_px - cfg.device.cx_px,
      cal.fit.placement_error_mm);
  const std::string text = fmt::format(
      "# This Kinect's constants (kinect-perception calibrate {}): put them in the [device] section of the "
      "config.\n{}",
      a.dump_dir, kp::device_toml(d));
  if (a.out.empty()) {
    std::fputs(text.c_str(), stdout);
    return kExitOk;
  }
  std::FILE* f = std::fopen(a.out.c_str(), "w");
  const bool ok = f && std::fputs(text.c_str(), f) >= 0;
  if ((f && std::fclose(f) != 0) || !ok) {
    fmt::print(stderr, "kinect-perception: cannot write {}\n", a.out);
    return kExitArgs;
  }
  return kExitOk;
}

int run_config(const std::string& check) {
  if (check.empty()) {
    fmt::print("{}", kp::default_config_toml());
    return kExitOk;
  }
  kp::Config cfg;
  std::string err;
  if (!kp::load_config_file(check, cfg, err)) {
    fmt::print(stderr, "kinect-perception: {}\n", err);
    return kExitArgs;
  }
  fmt::print("{}: ok\n", check);
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"kinect-perception: Kinect v1 perception firmware for Eurobot (paper: Greuter et al., 2011)"};
  app.require_subcommand(1);

  ReplayArgs ra;
  CLI::App* replay =
      app.add_subcommand("replay", "Replay a fakenect dump and write detections as JSON Lines");
  replay->add_option("DUMP_DIR", ra.dump_dir, "fakenect dump directory (INDEX.txt)")->required();
  replay->add_option("--config", ra.config, "TOML configuration file");
  CLI::Option* pose =
      replay->add_option("--pose", ra.pose, "fixed robot pose X_MM,Y_MM,HEADING_DEG (field frame)");
  CLI::Option* plog = replay->add_option("--pose-log", ra.pose_log,
                                         "CSV device_timestamp,x_mm,y_mm,heading_deg, interpolated");
  CLI::Option* cin = replay->add_option(
      "--can-in", ra.can_in, "take poses (and commands) from a candump -L log of the motion controller");
  pose->excludes(plog);
  pose->excludes(cin);
  plog->excludes(cin);
  replay->add_option("--out", ra.out, "output file (default: standard output)");
  replay->add_option("--can-log", ra.can_log,
                     "also write the CAN frames the robot would send, as a candump -L log");
  replay->add_flag("--summary", ra.summary, "print one line per frame with its detections on standard error");
  replay->add_flag("--debug", ra.debug,
                   "add every cluster of at least classify.min_pixels with why it was kept or dropped");

  kp::RunOptions ro;
  CLI::App* run =
      app.add_subcommand("run", "Run on the robot: libfreenect (or fakenect with FAKENECT_PATH), 30 Hz loop");
  run->add_option("--config", ro.config, "TOML configuration file");
  run->add_option("--pose", ro.pose, "fixed robot pose X_MM,Y_MM,HEADING_DEG (field frame)");
  run->add_option("--out", ro.out, "write JSON Lines of every processed frame");
  CLI::Option* rcl =
      run->add_option("--can-log", ro.can_log, "write the CAN frames instead of sending them (candump -L)");
  CLI::Option* rcan =
      run->add_option("--can", ro.can, "SocketCAN interface: send detections, receive poses/commands");
  rcan->excludes(rcl);  // the config's run.can_interface is checked against --can-log in run_live
  run->add_option("--tx-burst", ro.tx_burst, "CAN frames per pacing tick (controller queue)")
      ->check(CLI::Range(1, 64));
  run->add_flag("--summary", ro.summary, "print one line per frame on standard error");
  run->add_option("--max-frames", ro.max_frames, "stop after this many frames")
      ->check(CLI::NonNegativeNumber);
  run->add_option("--rate", ro.rate_hz, "loop and status rate (Hz; default run.rate_hz)")
      ->check(CLI::Range(1.0, 100.0));
  run->add_option("--fifo", ro.fifo_priority, "SCHED_FIFO priority of the loop (1-99)")
      ->check(CLI::Range(0, 99));
  run->add_flag("--mlock", ro.mlock, "lock all memory (mlockall)");
  run->add_option("--cpu", ro.cpu, "pin the loop to this CPU")->check(CLI::Range(-1, 1023));

  CalibrateArgs ca;
  CLI::App* calibrate = app.add_subcommand(
      "calibrate", "Fit this Kinect's depth constants from a dump of pawns at known spots (prints [device])");
  calibrate->add_option("DUMP_DIR", ca.dump_dir, "fakenect dump of the calibration scene")->required();
  calibrate->add_option("--known", ca.known,
                        "TOML file of the elements' field positions ([[object]] class, x_mm, y_mm) and the "
                        "robot's [reported_pose] (default: DUMP_DIR/truth.toml)");
  calibrate->add_option("--pose", ca.pose, "robot pose X_MM,Y_MM,HEADING_DEG (default: the file's)");
  calibrate->add_option("--config", ca.config, "TOML configuration file (mount, thresholds)");
  calibrate->add_option("--out", ca.out, "write the [device] section here (default: standard output)");

  CLI::App* dbc =
      app.add_subcommand("can-dbc", "Print the DBC description of the CAN protocol (default base id)");

  std::string check;
  CLI::App* config =
      app.add_subcommand("config", "Print the documented default configuration, or check a file");
  config->add_option("--check", check, "TOML file to validate");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitArgs;
  }
  if (*replay) return run_replay(ra);
  if (*run) return kp::run_live(ro);
  if (*calibrate) return run_calibrate(ca);
  if (*config) return run_config(check);
  if (*dbc) {
    fmt::print("{}", kp::can_dbc_text());
    return kExitOk;
  }
  return kExitArgs;
}
