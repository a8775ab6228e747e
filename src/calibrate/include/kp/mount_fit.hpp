// The mount (pitch, roll, height) estimated from the floor a dump sees: a robust plane over all its frames.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "kp/depth_model.hpp"
#include "kp/types.hpp"

namespace kp {

/// Parameters of the floor-plane estimate (kinect-perception calibrate --mount).
struct MountFitConfig {
  int sample_step_px = 2;             ///< every n-th column and row of each frame (px)
  int max_frames = 30;                ///< at most this many depth frames, spread over the dump (count)
  double max_depth_mm = 3000.0;       ///< samples farther along the optical axis are left out (mm)
  double noise_at_1m_mm = 2.7;        ///< the depth noise at 1 m, growing with depth^2 (mm; kinect-v1.md)
  double min_band_mm = 4.0;           ///< a sample is on a plane within 3 x the noise at its depth, at least
  double ransac_band_mm = 20.0;       ///< ... this and at most this (mm)
  int ransac_iterations = 2000;       ///< hypotheses tried (count)
  std::size_t ransac_scored = 20000;  ///< samples each hypothesis is scored on, drawn once (count)
  int refine_passes = 4;              ///< weighted least-squares passes on the inliers (count)
  double up_cone_deg = 70.0;          ///< the plane's normal within this of the camera's up axis (degrees)
  std::size_t min_inliers = 3000;     ///< fewer floor points: too little floor seen (count)
  double min_floor_share = 0.10;      ///< ... or fewer than this share of the valid samples (1)
  std::uint32_t seed = 1;             ///< RANSAC's random draws: the same input gives the same estimate
};

/// A plane fitted in the camera frame (X right, Y up, looking along -Z): n . p = -distance_mm on it.
struct PlaneFit {
  bool ok = false;
  double nx = 0.0, ny = 1.0, nz = 0.0;  ///< unit normal, towards the camera's side of the plane (1)
  double distance_mm = 0.0;             ///< the camera's optical centre above the plane (mm)
  double rms_mm = 0.0;                  ///< RMS distance of the inliers from the plane (mm)
  std::size_t inliers = 0;              ///< samples on the final plane (count)
  std::size_t samples = 0;              ///< samples offered (count)
};

/// Appends the camera-frame points of every step-th valid pixel nearer than max_depth_mm (mm).
void sample_camera_points(const std::uint16_t* raw, const DepthModel& model, const MountFitConfig& c,
                          std::vector<Vec3f>& out);

/// RANSAC over planes whose normal lies within up_cone_deg of the camera's up axis, then weighted least
/// squares on the inliers (weights 1 / depth^4: the Kinect's depth noise grows with the square of depth).
/// ok is false when there are fewer inliers than min_inliers or min_floor_share.
PlaneFit fit_floor_plane(const std::vector<Vec3f>& points, const MountFitConfig& c);

/// What calibrate --mount found.
struct MountEstimate {
  bool ok = false;
  std::string error;             ///< why not ok (too little floor, unreadable dump)
  double pitch_deg = 0.0;        ///< tilt of the optical axis below horizontal (degrees, + = down)
  double roll_deg = 0.0;         ///< rotation about the optical axis (degrees, + = left side up)
  double height_mm = 0.0;        ///< optical centre above the floor (mm)
  int frames = 0;                ///< depth frames used (count)
  PlaneFit plane;                ///< the fitted plane itself
  int accel_samples = 0;         ///< accelerometer files that read something (count)
  double accel_pitch_deg = 0.0;  ///< their mean pitch (degrees), when accel_samples > 0
};

/// Pitch, roll and height of the mount whose camera sees the floor as plane p (the inverse of
/// mount_rotation: the floor's normal in the camera frame is (-sin r cos p, cos r cos p, sin p)).
MountEstimate mount_from_plane(const PlaneFit& p);

/// Every depth frame of the dump with constants d, and the accelerometer files for comparison. False (with
/// error) only if the dump cannot be read; too little floor gives out.ok false with out.error.
bool estimate_mount_from_dump(const std::string& dir, const DeviceConstants& d, const MountFitConfig& c,
                              MountEstimate& out, std::string& error);

}  // namespace kp
