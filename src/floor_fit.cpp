// Stage 3a: iteratively trimmed least-squares plane z = a x + b y + c over sampled pixels near the floor.
#include "kp/floor_fit.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <numbers>

namespace kp {

FloorFitter::FloorFitter(const FloorConfig& cfg) : cfg_(cfg) {
  const int step = cfg_.sample_step_px < 1 ? 1 : cfg_.sample_step_px;
  cfg_.sample_step_px = step;
  samples_.reserve(static_cast<std::size_t>((kWidth / step + 1) * (kHeight / step + 1)));
}

FloorPlane FloorFitter::fit(const std::uint16_t* raw, const DepthModel& model, const RobotRays& rays) {
  FloorPlane fallback;
  if (!cfg_.enabled) {
    fallback.fallback_reason = "floor fit disabled";
    return fallback;
  }
  samples_.clear();
  const float band0 = static_cast<float>(cfg_.search_band_mm);
  const float max_r2 = static_cast<float>(cfg_.max_range_mm * cfg_.max_range_mm);
  for (int v = 0; v < kHeight; v += cfg_.sample_step_px) {
    for (int u = 0; u < kWidth; u += cfg_.sample_step_px) {
      const int i = v * kWidth + u;
      const float d = model.depth_mm(raw[i]);
      if (d <= 0.0f) continue;
      const Vec3f p = rays.point(i, d);
      if (std::fabs(p.z) > band0 || p.x * p.x + p.y * p.y > max_r2) continue;
      samples_.push_back(p);
    }
  }

  double a = 0.0, b = 0.0, c = 0.0;
  const int iters = cfg_.iterations < 1 ? 1 : cfg_.iterations;
  const double shrink = std::pow(cfg_.final_band_mm / cfg_.search_band_mm, 1.0 / iters);
  double band = cfg_.search_band_mm;
  std::uint32_t n = 0;
  double rms = 0.0, min_x = 0, max_x = 0, min_y = 0, max_y = 0, mean_x = 0, mean_y = 0;
  for (int it = 0; it < iters; ++it) {
    band *= shrink;  // the first pass already uses a tighter band than the search band
    // normal equations of z = a x + b y + c over the inliers, as plain sums (double: x^2 sums reach 1e11)
    double sx = 0, sy = 0, sz = 0, sxx = 0, sxy = 0, syy = 0, sxz = 0, syz = 0;
    float lo_x = 1e30f, hi_x = -1e30f, lo_y = 1e30f, hi_y = -1e30f;
    const auto fa = static_cast<float>(a), fb = static_cast<float>(b), fc = static_cast<float>(c);
    const auto fband = static_cast<float>(band);
    n = 0;
    for (const Vec3f& p : samples_) {
      if (std::fabs(p.z - (fa * p.x + fb * p.y + fc)) > fband) continue;
      const double x = p.x, y = p.y, z = p.z;
      sx += x;
      sy += y;
      sz += z;
      sxx += x * x;
      sxy += x * y;
      syy += y * y;
      sxz += x * z;
      syz += y * z;
      ++n;
      lo_x = std::min(lo_x, p.x);
      hi_x = std::max(hi_x, p.x);
      lo_y = std::min(lo_y, p.y);
      hi_y = std::max(hi_y, p.y);
    }
    min_x = lo_x;
    max_x = hi_x;
    min_y = lo_y;
    max_y = hi_y;
    mean_x = sx;
    mean_y = sy;
    if (n < static_cast<std::uint32_t>(cfg_.min_points)) {
      fallback.fallback_reason = "too little floor visible";
      fallback.points = n;
      return fallback;
    }
    Eigen::Matrix3d ata;
    ata << sxx, sxy, sx, sxy, syy, sy, sx, sy, static_cast<double>(n);
    const Eigen::Vector3d atb(sxz, syz, sz);
    const Eigen::Vector3d sol = ata.ldlt().solve(atb);
    if (!sol.allFinite()) {
      fallback.fallback_reason = "degenerate floor samples";
      return fallback;
    }
    a = sol.x();
    b = sol.y();
    c = sol.z();
  }
  mean_x /= n;
  mean_y /= n;
  double ss = 0.0;
  for (const Vec3f& p : samples_) {
    const double r = p.z - (a * p.x + b * p.y + c);
    if (std::fabs(r) <= band) ss += r * r;
  }
  rms = std::sqrt(ss / n);

  if (max_x - min_x < cfg_.min_spread_mm || max_y - min_y < cfg_.min_spread_mm) {
    fallback.fallback_reason = "floor samples too concentrated";
    fallback.points = n;
    return fallback;
  }
  const double tilt_deg = std::atan(std::sqrt(a * a + b * b)) * 180.0 / std::numbers::pi;
  const double offset = a * mean_x + b * mean_y + c;
  if (tilt_deg > cfg_.max_tilt_deg) {
    fallback.fallback_reason = "fitted floor tilted beyond floor.max_tilt_deg";
    fallback.points = n;
    return fallback;
  }
  if (std::fabs(offset) > cfg_.max_offset_mm) {
    fallback.fallback_reason = "fitted floor beyond floor.max_offset_mm";
    fallback.points = n;
    return fallback;
  }
  FloorPlane plane;
  plane.a = static_cast<float>(a);
  plane.b = static_cast<float>(b);
  plane.c_mm = static_cast<float>(c);
  plane.fitted = true;
  plane.points = n;
  plane.rms_mm = static_cast<float>(rms);
  return plane;
}

}  // namespace kp
