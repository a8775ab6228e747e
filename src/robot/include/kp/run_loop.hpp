// `kinect-perception run`: the fixed-rate loop on the robot (libfreenect source, pipeline, outputs, status).
#pragma once

#include <optional>
#include <string>

#include "kp/log.hpp"

namespace kp {

/// Options of the run subcommand.
struct RunOptions {
  std::string config;      ///< TOML file ("" = defaults)
  std::string pose;        ///< fixed pose X_MM,Y_MM,HEADING_DEG ("" = none)
  std::string out;         ///< JSON Lines file ("" = none)
  std::string can_log;     ///< candump -L file of everything sent ("" = none)
  std::string can;         ///< SocketCAN interface ("" = run.can_interface)
  int tx_burst = 0;        ///< CAN frames per pacing tick (0 = run.tx_burst)
  long tx_tick_us = 1000;  ///< pacing tick (us)
  bool summary = false;    ///< a line per frame on standard error
  long max_frames = 0;     ///< stop after this many processed frames (0 = run until stopped or end of dump)
  double rate_hz = 0.0;    ///< status rate and frame budget (Hz; 0 = run.rate_hz)
  int fifo_priority = -1;  ///< SCHED_FIFO priority (1-99, 0 = none; -1 = run.fifo_priority)
  bool mlock = false;      ///< lock all memory (or run.mlock)
  int cpu = -2;            ///< pin the loop to this CPU (-1 = any; -2 = run.cpu)
  std::optional<LogLevel> log_level;  ///< --log-level (none: run.log_level)
  bool station = false;  ///< `station`: the config's [station] place, the robots out (no CAN, no GPIO)
  std::string csv;       ///< station: CSV of the robots ("" = none)
  std::string record;    ///< a new or empty directory: every frame recorded as a dump, the CAN input beside
                         ///< it as can-in.log ("" = none)
};

/// Runs until SIGINT/SIGTERM, max_frames, or the end of a fakenect dump (on the robot, or as the station).
/// Returns the exit status.
int run_live(const RunOptions& o);

}  // namespace kp
