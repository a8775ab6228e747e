// `kinect-perception bench`: replays simulated constellations and scores them like the paper's Tables 1-3.
#pragma once

#include <string>
#include <vector>

namespace kp {

struct BenchOptions {
  std::vector<std::string> dirs;  ///< constellation directories (truth.toml + dump), or their parents
  std::string config;             ///< TOML config ("" = defaults)
  std::string json;               ///< also write the results here ("" = no)
  bool misses = false;            ///< print every miss, confusion and false detection (robot frame)
  bool calibrate = false;         ///< calibrate each constellation's sensor from its calibration/ dump first
};

/// Prints per set the paper's table and recall, precision, confusion and position error; returns the exit
/// status.
int run_bench(const BenchOptions& o);

}  // namespace kp
