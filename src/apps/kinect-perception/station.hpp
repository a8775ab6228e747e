// `kinect-perception station calibrate`: a station's pose on the field from landmarks and the floor.
#pragma once

#include <string>

namespace kp {

/// Options of station calibrate.
struct StationArgs {
  std::string dump_dir;   ///< fakenect dump from the station
  std::string landmarks;  ///< TOML file of [[landmark]] u_px, v_px, x_mm, y_mm, z_mm
  std::string config;     ///< TOML configuration ("" = defaults: the device constants)
  std::string out;        ///< write the result here ("" = standard output)
  bool json = false;      ///< one JSON object instead of the text report
};

/// Calibrates and fills text with the pose and each landmark's residual (or the JSON object); returns the
/// exit status (1: the dump, too few landmarks with a depth; 2: arguments, config or landmarks file).
int station_calibrate(const StationArgs& a, std::string& text);

}  // namespace kp
