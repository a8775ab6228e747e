// The station's extrinsics: where a Kinect beside the field stands and how it looks, from landmarks (a pixel
// and a field position each) and the floor it sees.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "kp/depth_model.hpp"
#include "kp/mount_fit.hpp"
#include "kp/types.hpp"

namespace kp {

/// A landmark: where it is in the image and on the field (a field corner, a square's corner, a start area's).
struct Landmark {
  double u_px = 0.0, v_px = 0.0;  ///< image column and row (px; sub-pixel allowed)
  double x_mm = 0.0, y_mm = 0.0;  ///< field frame (mm)
  double z_mm = 0.0;              ///< height above the floor (mm; 0 for marks on the floor)
};

/// A rigid transform: field = rotation * camera + translation (mm).
struct RigidTransform {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return rotation * p + translation; }
};

/// The weighted least-squares rigid transform taking from[i] to to[i] (Kabsch/Umeyama by SVD, no scale, no
/// reflection): the one minimising sum w[i] |R from[i] + t - to[i]|^2. At least three points off one line.
RigidTransform weighted_rigid_transform(std::span<const Eigen::Vector3d> from,
                                        std::span<const Eigen::Vector3d> to, std::span<const double> w);

/// The camera-frame point of a landmark's pixel: the median raw value of the valid pixels in the 5 x 5
/// window around it, at the landmark's sub-pixel direction; false if fewer than 5 of them are valid.
bool landmark_camera_point(const std::uint16_t* raw, const DepthModel& model, const Landmark& l,
                           Eigen::Vector3d& out);

/// What the station calibration found.
struct StationFit {
  bool ok = false;
  std::string error;                ///< why not ok
  RigidTransform camera_to_field;   ///< field = R camera + t (mm)
  bool floor_refined = false;       ///< the floor plane set the tilt and the height
  PlaneFit floor;                   ///< that plane (camera frame)
  std::vector<double> residual_mm;  ///< per landmark: |R p + t - field position| after the fit (mm)
  std::vector<bool> rejected;       ///< per landmark: left out of the fit as an outlier
  double rms_mm = 0.0;              ///< their RMS (mm)
  double height_mm = 0.0;           ///< the optical centre above the floor (mm)
  double x_mm = 0.0, y_mm = 0.0;    ///< ... and where it stands on the field (mm)
  double pitch_deg = 0.0;           ///< optical axis below horizontal (degrees, + = down)
  double roll_deg = 0.0;            ///< about the optical axis (degrees, + = left side up)
  double yaw_deg = 0.0;             ///< optical axis counter-clockwise from field +x (degrees)
};

/// Station extrinsics from landmarks seen at camera points cam[i] (at least 4):
/// 1. the rigid transform by weighted SVD, weights 1 / d^2 (d: the landmark's range; the Kinect's depth
///    error grows with d^2);
/// 2. refined by the floor plane fitted to floor_points (camera frame; RANSAC then least squares): the tilt
///    turned so that the plane's normal is up and the height set to the plane's distance, then the yaw and
///    the position on the field solved again on the landmarks (weighted, in the plane), and last those three
///    adjusted to bring the landmarks' predicted pixels nearest to theirs (Gauss-Newton; the device's
///    constants project). Without enough floor the SVD result stands (floor_refined false).
/// A landmark whose residual is more than max(reject_min_mm, 3 x the median) is left out and the fit done
/// again, the worst first, while at least 4 remain (a mark hidden by a robot, or a wrong pixel).
StationFit fit_station(std::span<const Landmark> landmarks, std::span<const Eigen::Vector3d> cam,
                       const std::vector<Vec3f>& floor_points, const DeviceConstants& device,
                       const MountFitConfig& floor_cfg, double reject_min_mm = 50.0);

/// Reads a landmarks file: [[landmark]] tables with u_px, v_px (inside the 640 x 480 image), x_mm, y_mm
/// and z_mm (optional, 0); false with a message naming the file and the landmark.
bool read_landmarks(const std::string& path, std::vector<Landmark>& out, std::string& error);

/// The station calibrated on a dump: each landmark's camera point the median over the frames (at most
/// floor_cfg.max_frames, spread over the dump) of its window's, the floor sampled in the same frames. False
/// with a message if the dump cannot be read or a landmark has a depth in no frame.
bool calibrate_station_from_dump(const std::string& dir, std::span<const Landmark> landmarks,
                                 const DeviceConstants& device, const MountFitConfig& floor_cfg,
                                 StationFit& out, std::string& error);

}  // namespace kp
