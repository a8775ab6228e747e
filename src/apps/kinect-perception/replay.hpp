// `kinect-perception replay`: a fakenect dump through the pipeline, out as JSON Lines and a candump log.
#pragma once

#include <optional>
#include <string>

#include "kp/log.hpp"

namespace kp {

/// Options of the replay subcommand.
struct ReplayArgs {
  std::string dump_dir;               ///< fakenect dump (INDEX.txt)
  std::string config;                 ///< TOML file ("" = defaults)
  std::string pose;                   ///< fixed pose X_MM,Y_MM,HEADING_DEG ("" = none)
  std::string pose_log;               ///< CSV of poses by device timestamp ("" = none)
  std::string can_in;                 ///< candump -L log of the motion controller's frames ("" = none)
  std::string out;                    ///< JSON Lines file ("" = standard output)
  std::string can_log;                ///< candump -L log of what the robot would send ("" = none)
  std::string csv;                    ///< --station: CSV of the robots ("" = none)
  bool station = false;               ///< the station mode: the config's [station] place, robots out
  std::string report;                 ///< pictures of the frames and index.html here ("" = none)
  int report_every = 1;               ///< ... of every Nth frame
  bool debug = false;                 ///< every cluster's verdict in the JSON
  bool summary = false;               ///< a line per frame on standard error
  std::optional<LogLevel> log_level;  ///< --log-level (none: the config's run.log_level)
};

/// Exit statuses of the robot's executable.
inline constexpr int kExitOk = 0;
inline constexpr int kExitDump = 1;  ///< unreadable dump or frame
inline constexpr int kExitArgs = 2;  ///< bad arguments or config, unwritable output

/// Replays every depth frame of the dump; returns the exit status.
int run_replay(const ReplayArgs& a);

}  // namespace kp
