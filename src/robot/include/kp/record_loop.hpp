// `kinect-perception record`: the live Kinect (or fakenect) into a fakenect dump, depth and accelerometer,
// behind the recorder's bounded queue.
#pragma once

#include <optional>
#include <string>

#include "kp/log.hpp"

namespace kp {

/// Options of the record subcommand.
struct RecordOptions {
  std::string out_dir;                ///< a new or empty directory
  std::string config;                 ///< TOML file ("" = defaults: the capture's settings)
  long frames = 0;                    ///< stop after this many frames (0: no limit)
  double seconds = 0.0;               ///< ... or after this long from the first frame (s; 0: no limit)
  std::optional<LogLevel> log_level;  ///< --log-level (none: run.log_level)
};

/// Records until the limit, SIGINT/SIGTERM, the end of a fakenect dump or a full disk; the dump is valid in
/// every case. Returns 0, 1 (the disk failed: what was written stays) or 2 (arguments, config, the target
/// directory or its free space).
int run_record(const RecordOptions& o);

}  // namespace kp
