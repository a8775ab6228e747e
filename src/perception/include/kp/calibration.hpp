// Per-device depth calibration from elements at known positions: the Kinect's own disparity offset, scale,
// focal length and principal point instead of the paper's nominal constants.
#pragma once

#include <span>
#include <string>

#include "kp/depth_model.hpp"
#include "kp/mount.hpp"
#include "kp/types.hpp"

namespace kp {

/// One element seen during calibration: where the firmware put its centre and where it really is.
struct CalibrationSample {
  float measured_x_mm, measured_y_mm;  ///< detected centre, robot frame (mm)
  float true_x_mm, true_y_mm;          ///< known centre, robot frame (mm)
};

/// The outcome of a calibration.
struct DeviceCalibration {
  bool ok = false;
  std::string error;                   ///< why not, if !ok
  DeviceConstants device;              ///< corrected constants (the nominal ones if !ok)
  int samples = 0;                     ///< samples used
  double range_rms_before_mm = 0.0;    ///< centre range error of the samples with the nominal constants (mm)
  double range_rms_after_mm = 0.0;     ///< ... predicted with the corrected constants (mm)
  double lateral_rms_before_mm = 0.0;  ///< centre error across the line of sight, nominal (mm)
  double lateral_rms_after_mm = 0.0;   ///< ... predicted, corrected (mm)
  double placement_error_mm = 0.0;  ///< the robot's sideways placement error the fit took out (mm, + = left)
};

/// Fits the constants the detections were made with away from the truth. The firmware's depth is
/// D_m = 10 s_n / (o_n - raw) while the device's is D = 10 s / (o - raw), so 1 / D_m = (s / s_n) / D -
/// (o - o_n) / (10 s_n): a straight line in 1 / D gives the scale and the offset. Likewise the firmware's ray
/// tangent (u - cx_n) / f_n = (cx - cx_n) / f_n + (f / f_n) tan: a straight line gives focal length and
/// principal point column (with a term in 1 / D for a sideways error of the robot's placement, which moves
/// near elements' bearings most; an error of its heading cannot be told from the principal point). Depths are
/// those of each element's nearest surface point (centre range minus radius_mm); needs at least 3 samples
/// spanning a range ratio of 1.8 (2 m and more for a good scale).
DeviceCalibration calibrate_device(const DeviceConstants& nominal, const MountConfig& mount,
                                   std::span<const CalibrationSample> samples, double radius_mm = 100.0,
                                   double slice_height_mm = 32.0);

}  // namespace kp
