// `kinect-perception run`: the fixed-rate loop on the robot (libfreenect source, pipeline, outputs, status).
#pragma once

#include <string>

namespace kp {

/// Options of the run subcommand.
struct RunOptions {
  std::string config;      ///< TOML file ("" = defaults)
  std::string pose;        ///< fixed pose X_MM,Y_MM,HEADING_DEG ("" = none)
  std::string out;         ///< JSON Lines file ("" = none)
  std::string can_log;     ///< candump -L file of everything sent ("" = none)
  std::string can;         ///< SocketCAN interface to send on and receive poses from ("" = none)
  int tx_burst = 8;        ///< frames handed to the CAN controller per pacing tick
  long tx_tick_us = 1000;  ///< pacing tick (us)
  bool summary = false;    ///< a line per frame on standard error
  long max_frames = 0;     ///< stop after this many processed frames (0 = run until stopped or end of dump)
  double rate_hz = 30.0;   ///< status rate and frame budget (Hz)
  int fifo_priority = 0;   ///< SCHED_FIFO priority of the loop (1-99; 0 = leave the scheduler alone)
  bool mlock = false;      ///< lock all memory (mlockall) so page faults never stall the loop
  int cpu = -1;            ///< pin the loop to this CPU (-1 = any)
};

/// Runs until SIGINT/SIGTERM, max_frames, or the end of a fakenect dump. Returns the exit status.
int run_live(const RunOptions& o);

}  // namespace kp
