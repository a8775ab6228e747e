// kinect-perception, the robot's executable: run, replay, record, calibrate, station, config and can-dbc.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "kinect_perception_can.h"
#include "kp/calibrate_dump.hpp"
#include "kp/can_encoder.hpp"
#include "kp/config.hpp"
#include "kp/log.hpp"
#include "kp/mount_fit.hpp"
#include "kp/pose_log.hpp"
#include "kp/record_loop.hpp"
#include "kp/run_loop.hpp"
#include "kp/truth.hpp"
#include "replay.hpp"
#include "station.hpp"

namespace {

using kp::kExitArgs;
using kp::kExitDump;
using kp::kExitOk;

// A number option's check that refuses NaN and the infinities (CLI::Range lets NaN through: every
// comparison with it is false).
const CLI::Validator kFinite(
    [](const std::string& text) {
      char* end = nullptr;
      const double v = std::strtod(text.c_str(), &end);
      return end != text.c_str() && std::isfinite(v) ? std::string() : "must be a finite number";
    },
    "FINITE");

struct CalibrateArgs {
  std::string dump_dir, known, pose, config, out;
  bool mount = false;  ///< --mount: the mount from the floor, not the device constants
  bool json = false;   ///< --mount --json: one JSON object instead of the [mount] section
};

// Writes text to out, or to standard output when out is empty.
int write_text(const std::string& text, const std::string& out) {
  if (out.empty()) {
    std::fputs(text.c_str(), stdout);
    return kExitOk;
  }
  std::FILE* f = std::fopen(out.c_str(), "w");
  const bool ok = f && std::fputs(text.c_str(), f) >= 0;
  if ((f && std::fclose(f) != 0) || !ok) {
    spdlog::error("cannot write {}", out);
    return kExitArgs;
  }
  return kExitOk;
}

// kinect-perception calibrate --mount: pitch, roll and height from the floor the dump sees.
int run_calibrate_mount(const CalibrateArgs& a) {
  kp::Config cfg;
  std::string err;
  if (!a.config.empty() && !kp::load_config_file(a.config, cfg, err)) {
    spdlog::error("{}", err);
    return kExitArgs;
  }
  kp::MountEstimate m;
  if (!kp::estimate_mount_from_dump(a.dump_dir, cfg.device, kp::MountFitConfig{}, m, err)) {
    spdlog::error("{}", err);
    return kExitDump;
  }
  if (!m.ok) {
    spdlog::error("calibrate --mount: {}: film more of the floor, with less in front of the sensor", m.error);
    return kExitDump;
  }
  spdlog::info("calibrate --mount: {} frames; the floor: {} of {} samples, RMS {:.1f} mm", m.frames,
               m.plane.inliers, m.plane.samples, m.plane.rms_mm);
  spdlog::info(
      "pitch {:.2f} deg, roll {:.2f} deg, height {:.1f} mm (the config: {:.2f} deg, {:.2f} deg, {:.1f} mm)",
      m.pitch_deg, m.roll_deg, m.height_mm, cfg.mount.pitch_deg, cfg.mount.roll_deg, cfg.mount.height_mm);
  if (m.accel_samples > 0)
    spdlog::info(
        "the accelerometer's pitch: {:.2f} deg over {} readings (the floor's is {:+.2f} deg from it)",
        m.accel_pitch_deg, m.accel_samples, m.pitch_deg - m.accel_pitch_deg);
  else
    spdlog::info("no accelerometer reading in the dump to compare the pitch with");
  const std::string text =
      a.json ? fmt::format(
                   "{{\"pitch_deg\": {:.3f}, \"roll_deg\": {:.3f}, \"height_mm\": {:.1f}, "
                   "\"plane_rms_mm\": {:.2f}, \"frames\": {}}}\n",
                   m.pitch_deg, m.roll_deg, m.height_mm, m.plane.rms_mm, m.frames)
             : fmt::format(
                   "# The mount seen from the floor (kinect-perception calibrate --mount {}): put it in the "
                   "[mount] section\n# of the config; yaw, forward_mm and lateral_mm cannot be seen from "
                   "the floor.\n[mount]\npitch_deg = {:.2f}\nroll_deg = {:.2f}\nheight_mm = {:.1f}\n",
                   a.dump_dir, m.pitch_deg, m.roll_deg, m.height_mm);
  return write_text(text, a.out);
}

// kinect-perception calibrate: the device constants from a dump of elements at known spots.
int run_calibrate(const CalibrateArgs& a) {
  if (a.mount) return run_calibrate_mount(a);
  kp::Config cfg;
  std::string err;
  if (!a.config.empty() && !kp::load_config_file(a.config, cfg, err)) {
    spdlog::error("{}", err);
    return kExitArgs;
  }
  const std::string known = a.known.empty() ? a.dump_dir + "/truth.toml" : a.known;
  kp::Truth truth;
  if (!kp::read_truth(known, truth, err)) {
    spdlog::error("{}", err);
    return kExitArgs;
  }
  kp::Pose2D pose = truth.reported_pose;
  if (!a.pose.empty() && !kp::parse_pose_arg(a.pose, pose, err)) {
    spdlog::error("{}", err);
    return kExitArgs;
  }
  kp::DumpCalibration cal;
  if (!kp::calibrate_from_dump({a.dump_dir, truth.objects, pose}, cfg, cal, err)) {
    spdlog::error("{}", err);
    return kExitDump;
  }
  spdlog::info("calibrate: {} frames, {} detections matched to the {} known elements ahead", cal.frames,
               cal.matched, cal.known);
  if (!cal.fit.ok) {
    spdlog::error("calibration failed: {}", cal.fit.error);
    return kExitDump;
  }
  const kp::DeviceConstants& d = cal.fit.device;
  spdlog::info(
      "depth error (RMS) {:.1f} -> {:.1f} mm, across the line of sight {:.1f} -> {:.1f} "
      "mm; "
      "offset {:+.2f} raw, scale {:+.2f} %, focal {:+.2f} %, principal point column {:+.1f} px (robot placed "
      "{:+.1f} mm sideways of the pose)",
      cal.fit.range_rms_before_mm, cal.fit.range_rms_after_mm, cal.fit.lateral_rms_before_mm,
      cal.fit.lateral_rms_after_mm, d.depth_offset_raw - cfg.device.depth_offset_raw,
      100.0 * (d.depth_scale_cm / cfg.device.depth_scale_cm - 1.0),
      100.0 * (d.focal_px / cfg.device.focal_px - 1.0), d.cx_px - cfg.device.cx_px,
      cal.fit.placement_error_mm);
  const std::string text = fmt::format(
      "# This Kinect's constants (kinect-perception calibrate {}): put them in the [device] section of the "
      "config.\n{}",
      a.dump_dir, kp::device_toml(d));
  return write_text(text, a.out);
}

int run_config(const std::string& check) {
  if (check.empty()) {
    fmt::print("{}", kp::default_config_toml());
    return kExitOk;
  }
  kp::Config cfg;
  std::string err;
  if (!kp::load_config_file(check, cfg, err)) {
    spdlog::error("{}", err);
    return kExitArgs;
  }
  fmt::print("{}: ok\n", check);
  return kExitOk;
}

// The subcommands' options; each returns its subcommand.
CLI::App* add_replay(CLI::App& app, kp::ReplayArgs& ra) {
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
  CLI::Option* station = replay->add_flag(
      "--station", ra.station,
      "the station mode: the Kinect stands where the config's [station] says; the robots out, tracked");
  station->excludes(pose)->excludes(plog)->excludes(cin);
  replay->add_option("--csv", ra.csv, "with --station: also write the robots as CSV")->needs(station);
  replay->add_option("--report", ra.report,
                     "write pictures of the frames (depth, mask, clusters, detections, the field map) and an "
                     "index.html into this directory");
  replay->add_option("--report-every", ra.report_every, "picture every Nth frame only")
      ->check(CLI::Range(1, 100000));
  replay->add_flag("--summary", ra.summary, "print one line per frame with its detections on standard error");
  replay->add_flag("--debug", ra.debug,
                   "add every cluster of at least classify.min_pixels with why it was kept or dropped");
  return replay;
}

CLI::App* add_run(CLI::App& app, kp::RunOptions& ro) {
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
  run->add_option("--record", ro.record,
                  "also record every frame into this new directory (a fakenect dump) and the CAN frames "
                  "received beside it (can-in.log, for replay --can-in)");
  run->add_option("--max-frames", ro.max_frames, "stop after this many frames")
      ->check(CLI::NonNegativeNumber);
  run->add_option("--rate", ro.rate_hz, "loop and status rate (Hz; default run.rate_hz)")
      ->check(kFinite & CLI::Range(1.0, 100.0));
  run->add_option("--fifo", ro.fifo_priority, "SCHED_FIFO priority of the loop (1-99)")
      ->check(CLI::Range(0, 99));
  run->add_flag("--mlock", ro.mlock, "lock all memory (mlockall)");
  run->add_option("--cpu", ro.cpu, "pin the loop to this CPU")->check(CLI::Range(-1, 1023));
  return run;
}

CLI::App* add_record(CLI::App& app, kp::RecordOptions& ro) {
  CLI::App* record = app.add_subcommand(
      "record",
      "Record the Kinect (or fakenect with FAKENECT_PATH) into a fakenect dump: depth and accelerometer, "
      "behind a bounded queue; valid after Ctrl-C, SIGTERM or a full disk");
  record->add_option("OUT_DIR", ro.out_dir, "a new or empty directory")->required();
  CLI::Option* frames =
      record->add_option("--frames", ro.frames, "stop after this many frames")->check(CLI::PositiveNumber);
  record->add_option("--seconds", ro.seconds, "stop after this long (s)")
      ->check(kFinite & CLI::Range(0.001, 86400.0))
      ->excludes(frames);
  record->add_option("--config", ro.config, "TOML configuration file (the capture's [run] settings)");
  return record;
}

CLI::App* add_calibrate(CLI::App& app, CalibrateArgs& ca) {
  CLI::App* calibrate = app.add_subcommand(
      "calibrate",
      "Fit this Kinect's depth constants from a dump of pawns at known spots (prints [device]), or with "
      "--mount its pitch, roll and height from the floor (prints [mount])");
  calibrate->add_option("DUMP_DIR", ca.dump_dir, "fakenect dump of the calibration scene")->required();
  CLI::Option* mount = calibrate->add_flag(
      "--mount", ca.mount, "estimate the mount from the floor over all frames (RANSAC, then least squares)");
  calibrate
      ->add_option("--known", ca.known,
                   "TOML file of the elements' field positions ([[object]] class, x_mm, y_mm) and the "
                   "robot's [reported_pose] (default: DUMP_DIR/truth.toml)")
      ->excludes(mount);
  calibrate->add_option("--pose", ca.pose, "robot pose X_MM,Y_MM,HEADING_DEG (default: the file's)")
      ->excludes(mount);
  calibrate->add_flag("--json", ca.json, "with --mount: print one JSON object instead of [mount]")
      ->needs(mount);
  calibrate->add_option("--config", ca.config,
                        "TOML configuration file (device constants, mount, thresholds)");
  calibrate->add_option("--out", ca.out, "write the section (or the JSON) here (default: standard output)");
  return calibrate;
}

CLI::App* add_station(CLI::App& app, kp::StationArgs& sa, kp::RunOptions& so) {
  CLI::App* station = app.add_subcommand(
      "station",
      "A Kinect beside the field (the ground-truth station): the robots on the field, tracked, as JSON "
      "Lines and CSV; libfreenect (or fakenect with FAKENECT_PATH)");
  station->require_subcommand(0, 1);
  station->add_option("--config", so.config, "TOML configuration file with the [station] section");
  station->add_option("--out", so.out, "write the robots of every frame as JSON Lines");
  station->add_option("--csv", so.csv, "write the robots as CSV (device_timestamp,track_id,x_mm,y_mm,vx,vy)");
  station->add_option("--max-frames", so.max_frames, "stop after this many frames")
      ->check(CLI::NonNegativeNumber);
  station->add_flag("--summary", so.summary, "print one line per frame on standard error");
  station->add_option("--record", so.record, "also record every frame into this new directory");
  CLI::App* calibrate = station->add_subcommand(
      "calibrate", "The station's pose on the field from landmarks and the floor; each landmark's residual");
  calibrate->add_option("DUMP_DIR", sa.dump_dir, "fakenect dump recorded by the station")->required();
  calibrate
      ->add_option("--landmarks", sa.landmarks,
                   "TOML file of [[landmark]] u_px, v_px (its pixel), x_mm, y_mm, z_mm (its field position; "
                   "z 0 on the floor): at least 4")
      ->required();
  calibrate->add_option("--config", sa.config, "TOML configuration file (the device constants)");
  calibrate->add_flag("--json", sa.json, "print one JSON object instead of the report");
  calibrate->add_option("--out", sa.out, "write the result here (default: standard output)");
  return station;
}

CLI::App* add_config(CLI::App& app, std::string& check) {
  CLI::App* config =
      app.add_subcommand("config", "Print the documented default configuration, or check a file");
  config->add_option("--check", check, "TOML file to validate");
  return config;
}

}  // namespace

namespace {

int run_main(int argc, char** argv) {
  CLI::App app{"kinect-perception: Kinect v1 perception firmware for Eurobot (paper: Greuter et al., 2011)"};
  app.set_version_flag("--version", std::string("kinect-perception ") + KP_VERSION + ", CAN protocol " +
                                        std::to_string(KP_CAN_PROTOCOL_VERSION));
  app.require_subcommand(1);
  app.fallthrough();
  std::string level;
  app.add_option("--log-level", level,
                 "trace, debug, info, warn, error or off (default: run.log_level, info)")
      ->check(CLI::IsMember(
          std::vector<std::string>(kp::log_level_names().begin(), kp::log_level_names().end())));
  kp::ReplayArgs ra;
  kp::RunOptions ro;
  CalibrateArgs ca;
  std::string check;
  CLI::App* replay = add_replay(app, ra);
  CLI::App* run = add_run(app, ro);
  CLI::App* calibrate = add_calibrate(app, ca);
  kp::RecordOptions rec;
  CLI::App* record = add_record(app, rec);
  kp::StationArgs sa;
  kp::RunOptions so;
  so.station = true;
  CLI::App* station = add_station(app, sa, so);
  CLI::App* config = add_config(app, check);
  CLI::App* dbc =
      app.add_subcommand("can-dbc", "Print the DBC description of the CAN protocol (default base id)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitArgs;
  }
  // run logs through a queue (its loop never waits on a write); the others write as they go, without threads
  ra.log_level = ro.log_level = so.log_level = rec.log_level = kp::parse_log_level(level);
  const bool station_live = *station && station->get_subcommands().empty();
  kp::LogOptions log;
  log.level = ra.log_level.value_or(kp::LogLevel::kInfo);
  log.mode = *run || station_live || *record ? kp::LogMode::kAsync : kp::LogMode::kSync;
  kp::init_logging(log);
  if (*replay) return kp::run_replay(ra);
  if (*run) return kp::run_live(ro);
  if (*calibrate) return run_calibrate(ca);
  if (*record) return kp::run_record(rec);
  if (station_live) return kp::run_live(so);
  if (*station) {
    std::string text;
    const int status = kp::station_calibrate(sa, text);
    return status == kExitOk ? write_text(text, sa.out) : status;
  }
  if (*config) return run_config(check);
  if (*dbc) {
    fmt::print("{}", kp::can_dbc_text());
    return kExitOk;
  }
  return kExitArgs;
}

}  // namespace

int main(int argc, char** argv) {
  return kp::run_guarded("kinect-perception", run_main, argc, argv);
}
