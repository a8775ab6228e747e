// Stage 2a: the mount's pitch and roll in each frame: the accelerometer and the floor fit, fused in a small
// Kalman filter, so that a bouncing robot's floor is searched where it is.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string_view>

#include "kp/mount.hpp"
#include "kp/types.hpp"

namespace kp {

/// Which measurements set the pitch and roll the rays of a frame are aimed with.
enum class AttitudeMode : std::uint8_t {
  kFused = 0,  ///< the accelerometer and the floor fit (the accelerometer reading zero: the floor fit alone)
  kFloor = 1,  ///< the floor fit alone (the filter predicts from the last frames' fits)
  kAccel = 2,  ///< the accelerometer alone
  kFixed = 3,  ///< the configured mount in every frame (the floor fit still corrects each frame's plane)
};

/// The filter's noise values and limits (docs/pipeline.md, "Attitude").
struct AttitudeConfig {
  AttitudeMode mode = AttitudeMode::kFused;
  double accel_noise_deg = 0.6;  ///< sigma of one accelerometer sample's pitch and roll, at least (degrees)
  double accel_noise_window = 10.0;   ///< frames over which the sample's noise is measured against the floor
  double accel_gate_sigma = 3.0;      ///< a sample this many sigma off the prediction is not used (count)
  double accel_max_dev_g = 0.15;      ///< a sample whose magnitude is this far from 1 g is not used (g)
  double floor_noise_deg = 0.1;       ///< sigma of the pitch and roll of one frame's floor fit (degrees)
  double angle_noise_deg = 0.15;      ///< sigma of the angle's own random change per frame (degrees)
  double accel_process_deg_s2 = 400;  ///< sigma of the angular acceleration (degrees / s^2)
  double start_sigma_deg = 1.0;       ///< sigma of the configured mount when the filter starts (degrees)
  double max_deviation_deg = 6.0;     ///< the estimate stays this close to the configured mount (degrees)
  double max_gap_s = 0.5;             ///< a longer gap between frames starts the filter again (s)
  double aim_step_deg = 0.5;          ///< the rays are aimed anew when the estimate moves this far (degrees)
  double refit_tilt_deg = 0.5;  ///< a floor fitted this tilted against the aim is fitted again (degrees)
  int refits = 2;               ///< at most this many such fits again per frame (count)
};

/// One accelerometer sample in the Kinect's axes (X right, Y up, Z forward, as libfreenect reports them; g).
struct AccelG {
  float x_g = 0.0f;
  float y_g = 0.0f;
  float z_g = 0.0f;
};

/// Pitch (+ = looking down) and roll (+ = left side up) of the optical axis (degrees).
struct Attitude {
  double pitch_deg = 0.0;
  double roll_deg = 0.0;
};

/// Where the pitch and roll the frame's rays were aimed with came from.
enum class AttitudeSource : std::uint8_t {
  kConfigured = 0,  ///< the configured mount
  kPredicted = 1,   ///< the filter's prediction from earlier frames, without a sample in this frame
  kAccel = 2,       ///< the prediction corrected by this frame's accelerometer sample
};

/// What became of the frame's accelerometer sample.
enum class AccelUse : std::uint8_t {
  kNone = 0,      ///< no sample came with the frame
  kZero = 1,      ///< all axes read zero (a Kinect 1473 or for Windows without its audio firmware)
  kRejected = 2,  ///< too far from 1 g (a shock) or from the prediction, or the mode does not use it
  kUsed = 3,      ///< fused
};

/// The frame's attitude, as the pipeline used and reports it.
struct AttitudeEstimate {
  Attitude aimed;  ///< the rays of this frame were aimed with this (degrees)
  Attitude fused;  ///< the filter's estimate after this frame's floor fit (degrees)
  Attitude accel;  ///< the frame's accelerometer sample alone, when accel_use is not kNone/kZero
  AttitudeSource source = AttitudeSource::kConfigured;
  AccelUse accel_use = AccelUse::kNone;
  bool floor_used = false;  ///< the floor fit of this frame entered the filter
  std::uint8_t refits = 0;  ///< floor fits made again, aimed at the floor the one before found
};

std::string_view attitude_source_text(AttitudeSource s);
std::string_view accel_use_text(AccelUse u);

/// The attitude of a sensor that measures gravity g_cam in camera axes (X right, Y up, looking along -Z):
/// g_cam = (sin r cos p, -cos r cos p, -sin p) for pitch p and roll r (any unit, any length).
Attitude attitude_from_gravity(const Eigen::Vector3d& g_cam);
/// The same for an accelerometer sample (its Z is the camera's -Z).
Attitude attitude_from_accel(const AccelG& a);
/// The attitude whose robot frame sees the fitted plane as the level floor: the plane z = a x + b y + c was
/// fitted in the robot frame of the rotation camera -> robot r.
Attitude attitude_from_floor(const FloorPlane& p, const Eigen::Matrix3d& r);

/// A constant-rate Kalman filter per axis (pitch, roll) over frames: state angle (degrees) and rate
/// (degrees / s), predicted by the frame interval, corrected by the accelerometer before the floor fit and by
/// the floor fit after it. No allocation.
class AttitudeFilter {
 public:
  AttitudeFilter(const AttitudeConfig& cfg, const MountConfig& mount);

  /// The attitude to aim the frame's rays with: the prediction to the frame's device time (60 MHz ticks),
  /// corrected by its accelerometer sample when the mode uses it. Fills est's aimed, source, accel fields.
  Attitude prior(std::uint32_t device_timestamp, const std::optional<AccelG>& accel, AttitudeEstimate& est);
  /// The frame's floor fit (made with the rays of rotation r) into the filter when the mode uses it; fills
  /// est's fused and floor_used.
  void correct(const FloorPlane& floor, const Eigen::Matrix3d& r, AttitudeEstimate& est);
  /// a within max_deviation_deg of the configured mount.
  Attitude bounded(const Attitude& a) const;
  /// Starts again from the configured mount (a new stream).
  void reset();

 private:
  struct Axis {
    double angle = 0.0;                ///< degrees
    double rate = 0.0;                 ///< degrees / s
    double p00 = 0, p01 = 0, p11 = 0;  ///< covariance (degrees^2, degrees^2 / s, degrees^2 / s^2)
    void predict(double dt, double q_acc, double q_angle);
    void update(double z, double r);
  };
  void start();
  bool fuse_accel(const AccelG& a, const Attitude& m);
  void clamp(Axis& a, double centre) const;
  Attitude state() const { return {pitch_.angle, roll_.angle}; }

  AttitudeConfig cfg_;
  Attitude configured_;
  Axis pitch_, roll_;
  double accel_var_ = 0.0;          ///< the accelerometer's noise measured against the floor fits (degrees^2)
  std::optional<Attitude> sample_;  ///< this frame's accelerometer sample, when near 1 g
  bool started_ = false;
  std::uint32_t last_ts_ = 0;
};

}  // namespace kp
