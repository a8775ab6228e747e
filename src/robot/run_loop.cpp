// `kinect-perception run`: the config and the command line resolved, the outputs opened (files behind writer
// threads, the CAN bus), the source and the loop wired, and the orderly or the hard exit.
#include "kp/run_loop.hpp"

#include <fmt/format.h>
#include <sched.h>
#include <spdlog/spdlog.h>
#include <sys/mman.h>

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <optional>

#include "kp/can_bus_sink.hpp"
#include "kp/dump_recorder.hpp"
#include "kp/line_output.hpp"
#include "kp/live_loop.hpp"
#include "kp/pose_log.hpp"
#include "kp/simd.hpp"
#include "kp/station_output.hpp"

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
  if (o.station) {  // the station sends nothing on a bus: its place is fixed, its output the files
    pose = station_pose(cfg.station);
    o.can.clear();
    o.can_log.clear();
  } else if (o.can.empty()) {
    o.can = cfg.run.can_interface;
  }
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
  if (!o.station && !o.pose.empty() && !parse_pose_arg(o.pose, p, error)) return false;
  if (!o.station && !o.pose.empty()) pose = p;
  return true;
}

// The loop's outputs: JSON Lines, the CAN bus (SocketCAN or a candump log) behind the paced queue, a summary.
// The files are written by a thread each, behind a bounded queue: the loop never waits on a disk.
struct LiveOutputs {
  LineFile out_file, can_file, csv_file, bus_file;
  std::optional<AsyncLines> out_q, can_q, csv_q, bus_q;
  std::optional<DumpRecorder> recorder;  ///< --record: the frames, and bus_q the CAN input beside them
  std::unique_ptr<CanTransport> transport;
  std::optional<TxQueue> tx;
  std::optional<JsonLinesSink> json;
  std::optional<StationJsonSink> station;
  std::optional<StationCsvSink> csv;
  std::optional<CanBusSink> bus;
  std::optional<SummarySink> summary;

  bool open(const RunOptions& o, FramePublisher& pub, std::string& error) {
    if (!o.record.empty() && !open_record(o.record, error)) return false;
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
    if (!o.csv.empty() && !csv_file.open(o.csv, error)) return false;
    if (!o.out.empty() && o.station) pub.add(station.emplace(out_q.emplace(out_file), o.out));
    if (!o.out.empty() && !o.station) pub.add(json.emplace(out_q.emplace(out_file), o.out));
    if (out_q) out_q->start();
    if (!o.csv.empty()) pub.add(csv.emplace(csv_q.emplace(csv_file), o.csv));
    if (csv_q) csv_q->start();
    if (transport)
      pub.add(bus.emplace(tx.emplace(*transport, o.tx_burst, pub.base() + KP_CAN_FRAME),
                          o.can.empty() ? o.can_log : o.can));
    if (o.summary) pub.add(summary.emplace());
    return true;
  }

  // The recording of the match: at least 10 s must fit (a full card later stops it, not the loop).
  bool open_record(const std::string& dir, std::string& error) {
    constexpr std::uint64_t kAtLeastFrames = 300;
    if (!check_record_target(dir, kAtLeastFrames, error) || !recorder.emplace(32).open(dir, error))
      return false;
    if (!bus_file.open(dir + "/can-in.log", error)) return false;
    bus_q.emplace(bus_file).start();
    return true;
  }

  // Writes what the queues hold, stops their threads and closes the files; false (each error logged) if a
  // write or a close failed. Lines the full queues dropped are counted in the log.
  bool close() {
    bool ok = true;
    if (recorder) {
      std::string e;
      const bool written = recorder->finish(e);
      const RecorderStats s = recorder->stats();
      spdlog::info(
          "--record: {} frames recorded ({} dropped: the disk did not keep up; {} lost to a disk error)",
          s.written, s.dropped, s.lost);
      if (!written) spdlog::error("--record: {}; the dump holds what was written", e);
      ok = written;
    }
    for (auto [q, f] : {std::pair{&out_q, &out_file}, std::pair{&can_q, &can_file},
                        std::pair{&csv_q, &csv_file}, std::pair{&bus_q, &bus_file}}) {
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
  if (o.station) {
    cfg = station_pipeline_config(cfg);
    cfg.gpio = GpioConfig{};  // no start cord or team switch beside the field
    spdlog::info("station at ({:.0f}, {:.0f}) mm, {:.0f} mm up, pitch {:.1f} deg, yaw {:.1f} deg", pose->x_mm,
                 pose->y_mm, cfg.mount.height_mm, cfg.mount.pitch_deg, cfg.station.yaw_deg);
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
  FreenectSource source({static_cast<std::int64_t>(cfg.run.stall_reopen_s * 1e6),
                         {cfg.run.capture_fifo_priority, cfg.run.capture_cpu},
                         FreenectSource::replaying_dump()});
  std::unique_ptr<GpioLines> gpio;
  if (cfg.gpio.any() && !(gpio = open_gpio(cfg.gpio, err))) {
    spdlog::error("{}", err);
    return 2;
  }
  LiveLoop loop(cfg, o, pose, pub,
                {source, steady_clock(), outs.transport.get(), outs.tx ? &*outs.tx : nullptr, gpio.get(),
                 &g_stop, outs.recorder ? &*outs.recorder : nullptr, outs.bus_q ? &*outs.bus_q : nullptr});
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
