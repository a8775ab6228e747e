// Calibrating a Kinect from a dump of elements at known positions (kinect-perception calibrate, bench).
#pragma once

#include <string>
#include <vector>

#include "kp/calibration.hpp"
#include "kp/config.hpp"
#include "kp/truth.hpp"
#include "kp/types.hpp"

namespace kp {

/// What a calibration run saw and fitted.
struct DumpCalibration {
  DeviceCalibration fit;  ///< the fitted constants (fit.ok false: see fit.error)
  int frames = 0;         ///< depth frames replayed
  int matched = 0;        ///< detections matched to a known element (all frames)
  int known = 0;          ///< known elements in view of the sensor
};

/// Replays every depth frame of dump_dir with cfg and the robot standing at pose, matches each element
/// detection to the nearest known element within match_mm (robot frame) and fits the device constants.
/// Repeats this passes times, each with the constants of the one before. False (with error) only if the dump
/// cannot be read; a fit that fails is reported in out.fit.
bool calibrate_from_dump(const std::string& dump_dir, const std::vector<TrueObject>& known,
                         const Pose2D& pose, const Config& cfg, DumpCalibration& out, std::string& error,
                         float match_mm = 150.0f, int passes = 3);

/// The [device] section of a config file with the fitted constants.
std::string device_toml(const DeviceConstants& d);

}  // namespace kp
