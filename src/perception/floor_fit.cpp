// Stage 3a: iteratively trimmed least-squares plane z = a x + b y + c over sampled pixels near the floor.
#include "kp/floor_fit.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>

#include "kp/simd.hpp"

namespace kp {

std::string_view fallback_text(FloorFallback f) {
  switch (f) {
    case FloorFallback::kNone:
      return "";
    case FloorFallback::kDisabled:
      return "floor fit disabled";
    case FloorFallback::kTooLittleFloor:
      return "too little floor visible";
    case FloorFallback::kDegenerate:
      return "degenerate floor samples";
    case FloorFallback::kConcentrated:
      return "floor samples too concentrated";
    case FloorFallback::kTiltedTooFar:
      return "fitted floor tilted beyond floor.max_tilt_deg";
    case FloorFallback::kOffsetTooFar:
      return "fitted floor beyond floor.max_offset_mm";
  }
  return "unknown";
}

namespace {

constexpr int kLanes = 8;  // independent partial sums: the compiler turns the lane loops into vector adds

// Sums over the inliers of the plane z = a x + b y + c (|residual| <= band), lane by lane in float (the
// coordinates are centred, so float keeps ~7 digits of sums that stay below 1e11), then added in double.
struct PlaneSums {
  double n = 0, sx = 0, sy = 0, sz = 0, sxx = 0, sxy = 0, syy = 0, sxz = 0, syz = 0;
};

using simd::V8;

PlaneSums plane_sums(const float* __restrict xs, const float* __restrict ys, const float* __restrict zs,
                     std::size_t count, float a, float b, float c, float band) {
  const V8 va = {a, a, a, a, a, a, a, a}, vb = {b, b, b, b, b, b, b, b}, vc = {c, c, c, c, c, c, c, c};
  const V8 vband = {band, band, band, band, band, band, band, band};
  const V8 zero = {}, one = zero + 1.0f;
  const simd::I8 no_sign = simd::I8{} + 0x7fffffff;
  PlaneSums out;
  constexpr std::size_t kBlock = 1024;  // flush the float lanes into double every kBlock samples
  for (std::size_t start = 0; start < count; start += kBlock) {
    const std::size_t end = std::min(count, start + kBlock);
    V8 n = zero, sx = zero, sy = zero, sz = zero, sxx = zero, sxy = zero, syy = zero, sxz = zero, syz = zero;
    for (std::size_t i = start; i < end; i += kLanes) {
      V8 x, y, z;  // (loaded by memcpy: a function returning V8 would change the ABI without AVX)
      std::memcpy(&x, xs + i, sizeof x);
      std::memcpy(&y, ys + i, sizeof y);
      std::memcpy(&z, zs + i, sizeof z);
      const V8 r = z - (va * x + vb * y + vc);
      // |r| <= band as the sign bit cleared (a NaN fails as in the two-sided test); an inlier's x, y, z as
      // masks, not products with a 0 / 1 weight: the same sums (0 * x is -0 for a negative x, and adding
      // -0 or +0 to a sum that starts at +0 gives the same sum)
      const simd::I8 in = reinterpret_cast<V8>(reinterpret_cast<simd::I8>(r) & no_sign) <= vband;
      const V8 w = reinterpret_cast<V8>(in & reinterpret_cast<simd::I8>(one));
      const V8 wx = reinterpret_cast<V8>(in & reinterpret_cast<simd::I8>(x));
      const V8 wy = reinterpret_cast<V8>(in & reinterpret_cast<simd::I8>(y));
      const V8 wz = reinterpret_cast<V8>(in & reinterpret_cast<simd::I8>(z));
      n += w;
      sx += wx;
      sy += wy;
      sz += wz;
      sxx += wx * x;
      sxy += wx * y;
      syy += wy * y;
      sxz += wx * z;
      syz += wy * z;
    }
    for (int k = 0; k < kLanes; ++k) {
      out.n += n[k], out.sx += sx[k], out.sy += sy[k], out.sz += sz[k], out.sxx += sxx[k];
      out.sxy += sxy[k], out.syy += syy[k], out.sxz += sxz[k], out.syz += syz[k];
    }
  }
  return out;
}

}  // namespace

FloorFitter::FloorFitter(const FloorConfig& cfg) : cfg_(cfg) {
  const int step = cfg_.sample_step_px < 1 ? 1 : cfg_.sample_step_px;
  cfg_.sample_step_px = step;
  const auto most = static_cast<std::size_t>((kWidth / step + 1) * (kHeight / step + 1) + kLanes);
  xs_.resize(most);
  ys_.resize(most);
  zs_.resize(most);
  xu_s_.resize(static_cast<std::size_t>(kWidth / step + 1 + kLanes));
}

FloorPlane FloorFitter::fit(const std::uint16_t* raw, const DepthModel& model, const RobotRays& rays) {
  FloorPlane fallback;
  if (!cfg_.enabled) {
    fallback.fallback = FloorFallback::kDisabled;
    return fallback;
  }
  const float band0 = static_cast<float>(cfg_.search_band_mm);
  const float max_r2 = static_cast<float>(cfg_.max_range_mm * cfg_.max_range_mm);
  // Sample pixels are kept eight at a time, in order; one that is invalid or far from the configured floor
  // gets a z no band admits, and eight of which none is near the floor are not kept at all (the rows above
  // the horizon and beyond the range: about half). No branch per sample: the loop vectorises, and whether a
  // pixel sees the floor is data, not a pattern a branch predictor could learn. x and y are centred on where
  // the optical axis meets the floor (float sums of squares then stay accurate).
  const Vec3f o = rays.origin(), col = rays.column_term(), axis = rays.row_term(kHeight / 2);
  const float reach = axis.z < -1e-3f ? std::min(-o.z / axis.z, static_cast<float>(cfg_.max_range_mm)) : 0.0f;
  const float x0 = o.x + reach * axis.x, y0 = o.y + reach * axis.y;
  const float* xu = model.ray_x_table();
  const int step = cfg_.sample_step_px;
  const int cols = (kWidth + step - 1) / step;
  for (int j = 0; j < cols; ++j) xu_s_[static_cast<std::size_t>(j)] = xu[j * step];  // the sampled columns
  // (vector + scalar broadcasts the scalar; no function returns a V8, which would change the ABI without AVX)
  const V8 zero = {};
  const V8 vox = zero + o.x, voy = zero + o.y, voz = zero + o.z, vcx = zero + col.x, vcy = zero + col.y,
           vcz = zero + col.z, vx0 = zero + x0, vy0 = zero + y0, vband = zero + band0, vr2 = zero + max_r2,
           vfar = zero + 1e30f;
  std::size_t count = 0;
  for (int v = 0; v < kHeight; v += step) {
    const Vec3f row = rays.row_term(v);
    const V8 vrx = zero + row.x, vry = zero + row.y, vrz = zero + row.z;
    const std::uint16_t* r = raw + v * kWidth;
    int j = 0;
    // 8 samples: depths by table lookup (dividing eight at a time, as the filter does, was slower here), the
    // rest as vectors
    for (; j + kLanes <= cols; j += kLanes) {
      V8 d;
      for (int k = 0; k < kLanes; ++k) d[k] = model.depth_mm(r[(j + k) * step]);
      V8 c;
      std::memcpy(&c, xu_s_.data() + j, sizeof c);
      const V8 x = vox + d * (c * vcx + vrx), y = voy + d * (c * vcy + vry), z = voz + d * (c * vcz + vrz);
      const auto keep = (d > zero) & (z <= vband) & (z >= -vband) & (x * x + y * y <= vr2);
      if (!simd::bits_from_lanes(keep)) continue;
      const V8 xc = x - vx0, yc = y - vy0, zk = keep ? z : vfar;
      std::memcpy(xs_.data() + count, &xc, sizeof xc);
      std::memcpy(ys_.data() + count, &yc, sizeof yc);
      std::memcpy(zs_.data() + count, &zk, sizeof zk);
      count += kLanes;
    }
    for (; j < cols; ++j) {  // (a sample step that does not divide 640 leaves a few)
      const int u = j * step;
      const float d = model.depth_mm(r[u]);
      const float c = xu[u];
      const float x = o.x + d * (c * col.x + row.x), y = o.y + d * (c * col.y + row.y),
                  z = o.z + d * (c * col.z + row.z);
      const bool keep = (d > 0.0f) & (std::fabs(z) <= band0) & (x * x + y * y <= max_r2);
      if (!keep) continue;
      xs_[count] = x - x0;
      ys_[count] = y - y0;
      zs_[count] = z;
      ++count;
    }
  }
  const std::size_t padded = (count + kLanes - 1) / kLanes * kLanes;
  for (std::size_t k = count; k < padded; ++k) xs_[k] = 0.0f, ys_[k] = 0.0f, zs_[k] = 1e30f;

  // in centred coordinates: z = a x' + b y' + cc, with cc = c + a x0 + b y0
  double a = 0.0, b = 0.0, cc = 0.0;
  const int iters = cfg_.iterations < 1 ? 1 : cfg_.iterations;
  const double shrink = std::pow(cfg_.final_band_mm / cfg_.search_band_mm, 1.0 / iters);
  double band = cfg_.search_band_mm;
  std::uint32_t n = 0;
  for (int it = 0; it < iters; ++it) {
    band *= shrink;  // the first pass already uses a tighter band than the search band
    const PlaneSums ps = plane_sums(xs_.data(), ys_.data(), zs_.data(), padded, static_cast<float>(a),
                                    static_cast<float>(b), static_cast<float>(cc), static_cast<float>(band));
    n = static_cast<std::uint32_t>(ps.n);
    if (n < static_cast<std::uint32_t>(cfg_.min_points)) {
      fallback.fallback = FloorFallback::kTooLittleFloor;
      fallback.points = n;
      return fallback;
    }
    Eigen::Matrix3d ata;
    ata << ps.sxx, ps.sxy, ps.sx, ps.sxy, ps.syy, ps.sy, ps.sx, ps.sy, ps.n;
    const Eigen::Vector3d atb(ps.sxz, ps.syz, ps.sz);
    const Eigen::Vector3d sol = ata.ldlt().solve(atb);
    if (!sol.allFinite()) {
      fallback.fallback = FloorFallback::kDegenerate;
      return fallback;
    }
    a = sol.x();
    b = sol.y();
    cc = sol.z();
  }
  // the inliers' spread, mean and residual of the last band (lane by lane, like the sums)
  double min_x = 1e30, max_x = -1e30, min_y = 1e30, max_y = -1e30, mean_x = 0.0, mean_y = 0.0, ss = 0.0;
  {
    const V8 one = zero + 1.0f, va = zero + static_cast<float>(a), vb = zero + static_cast<float>(b),
             vc = zero + static_cast<float>(cc), last_band = zero + static_cast<float>(band);
    V8 lo_x = zero + 1e30f, hi_x = zero - 1e30f, lo_y = lo_x, hi_y = hi_x, sx = zero, sy = zero, srr = zero,
       cnt = zero;
    for (std::size_t k = 0; k < padded; k += kLanes) {
      V8 x, y, z;
      std::memcpy(&x, xs_.data() + k, sizeof x);
      std::memcpy(&y, ys_.data() + k, sizeof y);
      std::memcpy(&z, zs_.data() + k, sizeof z);
      const V8 r = z - (va * x + vb * y + vc);
      const auto in = (r <= last_band) & (r >= -last_band);
      lo_x = (in & (x < lo_x)) ? x : lo_x;
      hi_x = (in & (x > hi_x)) ? x : hi_x;
      lo_y = (in & (y < lo_y)) ? y : lo_y;
      hi_y = (in & (y > hi_y)) ? y : hi_y;
      const V8 w = in ? one : zero;
      sx += w * x;
      sy += w * y;
      srr += w * r * r;
      cnt += w;
    }
    double inliers = 0.0;
    for (int k = 0; k < kLanes; ++k) {
      min_x = std::min(min_x, double{lo_x[k]});
      max_x = std::max(max_x, double{hi_x[k]});
      min_y = std::min(min_y, double{lo_y[k]});
      max_y = std::max(max_y, double{hi_y[k]});
      mean_x += sx[k];
      mean_y += sy[k];
      ss += srr[k];
      inliers += cnt[k];
    }
    n = std::max(static_cast<std::uint32_t>(inliers), 1u);
  }
  const double c = cc - a * x0 - b * y0;
  mean_x = mean_x / n + x0;
  mean_y = mean_y / n + y0;
  const double rms = std::sqrt(ss / n);
  if (max_x - min_x < cfg_.min_spread_mm || max_y - min_y < cfg_.min_spread_mm) {
    fallback.fallback = FloorFallback::kConcentrated;
    fallback.points = n;
    return fallback;
  }
  const double tilt_deg = std::atan(std::sqrt(a * a + b * b)) * 180.0 / std::numbers::pi;
  const double offset = a * mean_x + b * mean_y + c;
  if (tilt_deg > cfg_.max_tilt_deg) {
    fallback.fallback = FloorFallback::kTiltedTooFar;
    fallback.points = n;
    return fallback;
  }
  if (std::fabs(offset) > cfg_.max_offset_mm) {
    fallback.fallback = FloorFallback::kOffsetTooFar;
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
