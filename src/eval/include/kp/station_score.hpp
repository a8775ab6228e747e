// The station bench: each constellation's station calibrated from its landmarks, and the station's figures
// (robots found per frame, the calibration against the true pose).
#pragma once

#include <string>
#include <vector>

#include "kp/config.hpp"

namespace kp {

/// A station set's figures over its constellations.
struct StationScore {
  int tried = 0, calibrated = 0;       ///< constellations with landmarks, and those calibrated (count)
  std::vector<float> yaw_error_deg;    ///< |calibrated - true| yaw per calibration (degrees)
  std::vector<float> tilt_error_deg;   ///< ... the larger of the pitch's and the roll's (degrees)
  std::vector<float> place_error_mm;   ///< ... the optical centre's x, y distance (mm)
  std::vector<float> height_error_mm;  ///< ... its height's (mm)
  long robot_frames = 0;               ///< frames with at least one robot at least half visible (frames)
  long all_found_frames = 0;           ///< ... of them, every such robot detected as a robot (frames)
};

/// Calibrates a station constellation (landmarks.toml beside its dump) on its own frames, as a team does
/// before a match, into out's [station]; compares it with station-truth.toml when there is one. False with
/// a message if the landmarks or the dump cannot be read or the fit fails (counted in score).
bool calibrate_bench_station(const std::string& dir, const Config& cfg, Config& out, StationScore& score,
                             std::string& error);

/// Prints the station figures (nothing when no constellation had landmarks).
void print_station(const StationScore& s);

}  // namespace kp
