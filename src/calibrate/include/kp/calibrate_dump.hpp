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

/// A dump of elements at known spots, as a team records it to calibrate its Kinect.
struct KnownScene {
  std::string dump_dir;           ///< fakenect dump
  std::vector<TrueObject> known;  ///< the elements' field positions
  Pose2D pose;                    ///< where the robot stood (field frame)
  float match_mm = 150.0f;        ///< a detection matches the nearest known element within this (mm)
  int passes = 3;                 ///< replays, each with the constants of the one before
};

/// Replays every depth frame of the scene's dump with cfg and the robot standing at its pose, matches each
/// element detection to the nearest known element and fits the device constants, passes times. False (with
/// error) only if the dump cannot be read; a fit that fails is reported in out.fit.
bool calibrate_from_dump(const KnownScene& scene, const Config& cfg, DumpCalibration& out,
                         std::string& error);

/// The [device] section of a config file with the fitted constants.
std::string device_toml(const DeviceConstants& d);

}  // namespace kp
