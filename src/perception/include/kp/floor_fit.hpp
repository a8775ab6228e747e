// Stage 3a: robust fit of the floor plane the sensor actually sees, bounded around the configured mount.
#pragma once

#include <cstdint>
#include <vector>

#include "kp/depth_model.hpp"
#include "kp/mount.hpp"
#include "kp/types.hpp"

namespace kp {

/// Parameters of the floor fit.
struct FloorConfig {
  bool enabled = true;           ///< false: always use the configured mount
  int sample_step_px = 4;        ///< sample every n-th column and row (px)
  double max_range_mm = 3500.0;  ///< ignore samples farther than this, horizontally (mm)
  double search_band_mm = 60.0;  ///< first pass: samples within this of the configured floor (mm)
  double final_band_mm = 12.0;   ///< last pass: inliers within this of the fitted plane (mm)
  int iterations = 4;            ///< passes, the band shrinking geometrically (count)
  int min_points = 300;          ///< fewer inliers: fall back to the configured mount (count)
  double max_tilt_deg = 2.0;     ///< the fit may differ from the mount by this much tilt (degrees)
  double max_offset_mm = 40.0;   ///< ... and this much height at the inliers' centre (mm)
  double min_spread_mm = 400.0;  ///< inliers must span this much forward and sideways (mm)
};

/// Fits h = 0 to the floor in one frame; buffers sized once at construction.
class FloorFitter {
 public:
  explicit FloorFitter(const FloorConfig& cfg);

  /// Fits the floor in robot coordinates from the configured mount; falls back to z = 0 when it cannot.
  FloorPlane fit(const std::uint16_t* raw, const DepthModel& model, const RobotRays& rays);
  /// fit() as built for x86-64-v3 (the default x86 build's AVX2 copy; simd::avx2_active() picks it).
  FloorPlane fit_avx2(const std::uint16_t* raw, const DepthModel& model, const RobotRays& rays);
  /// The plane the last fit that fell back with kTiltedTooFar or kOffsetTooFar found (a, b, c, inliers).
  const FloorPlane& found() const { return found_; }

 private:
  std::size_t sample(const std::uint16_t* raw, const DepthModel& model, const RobotRays& rays, float x0,
                     float y0);
  bool solve(std::size_t padded, double& a, double& b, double& cc, double& band, FloorPlane& why);

  FloorConfig cfg_;
  FloorPlane found_;  // the last plane rejected as tilted or offset too far
  // samples near the configured floor, structure of arrays, x and y relative to where the optical axis meets
  // the floor (mm); padded to a multiple of kLanes with samples that never pass the band test
  std::vector<float> xs_, ys_, zs_;
  std::vector<float> xu_s_;  // x_u of the sampled columns (1)
};

/// Height of a robot-frame point above a plane (mm).
inline float height_above(const FloorPlane& p, float inv_norm, const Vec3f& q) {
  return (q.z - p.a * q.x - p.b * q.y - p.c_mm) * inv_norm;
}

}  // namespace kp
