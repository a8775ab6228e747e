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

// The samples as planes of x, y and z (count a multiple of kLanes).
struct SampleSpan {
  const float* __restrict xs;
  const float* __restrict ys;
  const float* __restrict zs;
  std::size_t count;
};

// z = a x + b y + c in float (the sums' plane) and the band around it (mm).
struct BandPlane {
  float a, b, c, band;
};

// Lane by lane partial sums of one block of samples (lane k: the samples 8 j + k).
struct LaneSums {
  float n[kLanes], sx[kLanes], sy[kLanes], sz[kLanes], sxx[kLanes], sxy[kLanes], syy[kLanes], sxz[kLanes],
      syz[kLanes];
};

using simd::NativeF;
using simd::NativeI;
constexpr int kLaneGroup = simd::kNativeLanes;

// The lanes first to first + kLaneGroup - 1 of the sums over samples [start, end) within the band of the
// plane (one lane group at a time: see simd::NativeF).
void group_sums(const SampleSpan& smp, std::size_t start, std::size_t end, int first, const BandPlane& p,
                LaneSums& out) {
  const float* __restrict xs = smp.xs;
  const float* __restrict ys = smp.ys;
  const float* __restrict zs = smp.zs;
  const NativeF zero = {};
  const NativeF va = zero + p.a, vb = zero + p.b, vc = zero + p.c, vband = zero + p.band;
  NativeI n = {};
  NativeF sx = zero, sy = zero, sz = zero, sxx = zero, sxy = zero, syy = zero, sxz = zero, syz = zero;
  for (auto i = start + static_cast<std::size_t>(first); i < end; i += kLanes) {
    NativeF x, y, z;
    simd::load(xs + i, x);
    simd::load(ys + i, y);
    simd::load(zs + i, z);
    const NativeF r = z - (va * x + vb * y + vc);
    // |r| <= band as the sign bit cleared (a NaN fails as in the two-sided test); an inlier's x, y, z as
    // masks, not products with a 0 / 1 weight: the same sums (0 * x is -0 for a negative x, and adding
    // -0 or +0 to a sum that starts at +0 gives the same sum); the count as minus the sum of the masks
    const NativeI in = simd::abs(r) <= vband;
    const NativeF wx = simd::zero_unless(in, x), wy = simd::zero_unless(in, y), wz = simd::zero_unless(in, z);
    n -= in;
    sx += wx;
    sy += wy;
    sz += wz;
    sxx += wx * x;
    sxy += wx * y;
    syy += wy * y;
    sxz += wx * z;
    syz += wy * z;
  }
  const NativeF count = simd::to_floats(n);
  simd::store(out.n + first, count);
  simd::store(out.sx + first, sx);
  simd::store(out.sy + first, sy);
  simd::store(out.sz + first, sz);
  simd::store(out.sxx + first, sxx);
  simd::store(out.sxy + first, sxy);
  simd::store(out.syy + first, syy);
  simd::store(out.sxz + first, sxz);
  simd::store(out.syz + first, syz);
}

// The least-squares sums of the samples within the band of the plane: lane by lane in float (the
// coordinates are centred, so float keeps ~7 digits of sums that stay below 1e11), then added in double,
// lane 0 first, every kBlock samples.
PlaneSums plane_sums(const SampleSpan& smp, const BandPlane& p) {
  PlaneSums out;
  constexpr std::size_t kBlock = 1024;
  for (std::size_t start = 0; start < smp.count; start += kBlock) {
    const std::size_t end = std::min(smp.count, start + kBlock);
    LaneSums s;
    for (int first = 0; first < kLanes; first += kLaneGroup) group_sums(smp, start, end, first, p, s);
    for (int k = 0; k < kLanes; ++k) {
      out.n += s.n[k], out.sx += s.sx[k], out.sy += s.sy[k], out.sz += s.sz[k], out.sxx += s.sxx[k];
      out.sxy += s.sxy[k], out.syy += s.syy[k], out.sxz += s.sxz[k], out.syz += s.syz[k];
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

namespace {

// The inliers of the last band: their spread, mean and residual (lane by lane, like the sums).
struct InlierSpread {
  double min_x = 1e30, max_x = -1e30, min_y = 1e30, max_y = -1e30, mean_x = 0.0, mean_y = 0.0, ss = 0.0;
  std::uint32_t n = 1;
};

// Lane by lane extremes and sums of the inliers (lane k: the samples 8 j + k).
struct LaneSpread {
  float lo_x[kLanes], hi_x[kLanes], lo_y[kLanes], hi_y[kLanes], sx[kLanes], sy[kLanes], srr[kLanes],
      cnt[kLanes];
};

// The lanes first to first + kLaneGroup - 1 of the inliers' spread (one lane group at a time, as group_sums).
void group_spread(const SampleSpan& smp, int first, const BandPlane& p, LaneSpread& out) {
  const NativeF zero = {};
  const NativeF va = zero + p.a, vb = zero + p.b, vc = zero + p.c, last_band = zero + p.band;
  NativeF lo_x = zero + 1e30f, hi_x = zero - 1e30f, lo_y = lo_x, hi_y = hi_x, sx = zero, sy = zero,
          srr = zero;
  NativeI cnt = {};
  for (auto k = static_cast<std::size_t>(first); k < smp.count; k += kLanes) {
    NativeF x, y, z;
    simd::load(smp.xs + k, x);
    simd::load(smp.ys + k, y);
    simd::load(smp.zs + k, z);
    const NativeF r = z - (va * x + vb * y + vc);
    const NativeI in = simd::abs(r) <= last_band;  // (a NaN fails as in the two-sided test)
    lo_x = in ? simd::min_of(x, lo_x) : lo_x;
    hi_x = in ? simd::max_of(x, hi_x) : hi_x;
    lo_y = in ? simd::min_of(y, lo_y) : lo_y;
    hi_y = in ? simd::max_of(y, hi_y) : hi_y;
    const NativeF wx = simd::zero_unless(in, x), wy = simd::zero_unless(in, y), wr = simd::zero_unless(in, r);
    sx += wx;
    sy += wy;
    srr += wr * r;
    cnt -= in;
  }
  const NativeF count = simd::to_floats(cnt);
  simd::store(out.lo_x + first, lo_x);
  simd::store(out.hi_x + first, hi_x);
  simd::store(out.lo_y + first, lo_y);
  simd::store(out.hi_y + first, hi_y);
  simd::store(out.sx + first, sx);
  simd::store(out.sy + first, sy);
  simd::store(out.srr + first, srr);
  simd::store(out.cnt + first, count);
}

InlierSpread inlier_spread(const SampleSpan& smp, const BandPlane& p) {
  LaneSpread l;
  for (int first = 0; first < kLanes; first += kLaneGroup) group_spread(smp, first, p, l);
  InlierSpread s;
  double inliers = 0.0;
  for (int k = 0; k < kLanes; ++k) {
    s.min_x = std::min(s.min_x, double{l.lo_x[k]});
    s.max_x = std::max(s.max_x, double{l.hi_x[k]});
    s.min_y = std::min(s.min_y, double{l.lo_y[k]});
    s.max_y = std::max(s.max_y, double{l.hi_y[k]});
    s.mean_x += l.sx[k];
    s.mean_y += l.sy[k];
    s.ss += l.srr[k];
    inliers += l.cnt[k];
  }
  s.n = std::max(static_cast<std::uint32_t>(inliers), 1u);
  return s;
}

FloorPlane fallback_plane(FloorFallback why, std::uint32_t points) {
  FloorPlane p;
  p.fallback = why;
  p.points = points;
  return p;
}

}  // namespace

// Samples on every step-th row and column near the configured floor, kept eight at a time, in order; one
// that is invalid or far from the configured floor gets a z no band admits, and eight of which none is near
// the floor are not kept at all (the rows above the horizon and beyond the range: about half). No branch per
// sample: the loop vectorises, and whether a pixel sees the floor is data, not a pattern a branch predictor
// could learn. x and y are centred on (x0, y0). Returns the samples' count, padded to kLanes.
std::size_t FloorFitter::sample(const std::uint16_t* raw, const DepthModel& model, const RobotRays& rays,
                                float x0, float y0) {
  const auto band0 = static_cast<float>(cfg_.search_band_mm);
  const auto max_r2 = static_cast<float>(cfg_.max_range_mm * cfg_.max_range_mm);
  const Vec3f o = rays.origin(), col = rays.column_term();
  const float* xu = model.ray_x_table();
  const int step = cfg_.sample_step_px;
  const int cols = (kWidth + step - 1) / step;
  for (int j = 0; j < cols; ++j) xu_s_[static_cast<std::size_t>(j)] = xu[j * step];  // the sampled columns
  // (vector + scalar broadcasts the scalar)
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
    // 8 samples: depths by table lookup (dividing eight at a time, as the filter does, is slower here), the
    // rest as vectors
    for (; j + kLanes <= cols; j += kLanes) {
      float depth[kLanes];
      for (int k = 0; k < kLanes; ++k) depth[k] = model.depth_mm(r[(j + k) * step]);
      V8 d;
      simd::load(depth, d);
      V8 c;
      simd::load(xu_s_.data() + j, c);
      const V8 x = vox + d * (c * vcx + vrx), y = voy + d * (c * vcy + vry), z = voz + d * (c * vcz + vrz);
      const auto keep = (d > zero) & (simd::abs(z) <= vband) & (x * x + y * y <= vr2);  // (|z|: a NaN fails)
      if (!simd::any(keep)) continue;
      const V8 xc = x - vx0, yc = y - vy0, zk = simd::select(keep, z, vfar);
      simd::store(xs_.data() + count, xc);
      simd::store(ys_.data() + count, yc);
      simd::store(zs_.data() + count, zk);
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
  return padded;
}

// Least squares in shrinking bands (in centred coordinates: z = a x' + b y' + cc); false with the reason in
// why when too few samples are left or they do not fix a plane.
bool FloorFitter::solve(std::size_t padded, double& a, double& b, double& cc, double& band, FloorPlane& why) {
  const int iters = cfg_.iterations < 1 ? 1 : cfg_.iterations;
  const double shrink = std::pow(cfg_.final_band_mm / cfg_.search_band_mm, 1.0 / iters);
  band = cfg_.search_band_mm;
  const SampleSpan smp{xs_.data(), ys_.data(), zs_.data(), padded};
  for (int it = 0; it < iters; ++it) {
    band *= shrink;  // the first pass already uses a tighter band than the search band
    const PlaneSums ps = plane_sums(smp, {static_cast<float>(a), static_cast<float>(b),
                                          static_cast<float>(cc), static_cast<float>(band)});
    const auto n = static_cast<std::uint32_t>(ps.n);
    if (n < static_cast<std::uint32_t>(cfg_.min_points)) {
      why = fallback_plane(FloorFallback::kTooLittleFloor, n);
      return false;
    }
    Eigen::Matrix3d ata;
    ata << ps.sxx, ps.sxy, ps.sx, ps.sxy, ps.syy, ps.sy, ps.sx, ps.sy, ps.n;
    const Eigen::Vector3d atb(ps.sxz, ps.syz, ps.sz);
    const Eigen::Vector3d sol = ata.ldlt().solve(atb);
    if (!sol.allFinite()) {
      why = fallback_plane(FloorFallback::kDegenerate, 0);
      return false;
    }
    a = sol.x();
    b = sol.y();
    cc = sol.z();
  }
  return true;
}

FloorPlane FloorFitter::KP_AVX2_ENTRY(fit)(const std::uint16_t* raw, const DepthModel& model,
                                           const RobotRays& rays) {
  KP_DISPATCH(fit_avx2(raw, model, rays));
  if (!cfg_.enabled) return fallback_plane(FloorFallback::kDisabled, 0);
  // x and y are centred on where the optical axis meets the floor (float sums of squares then stay accurate)
  const Vec3f o = rays.origin(), axis = rays.row_term(kHeight / 2);
  const float reach = axis.z < -1e-3f ? std::min(-o.z / axis.z, static_cast<float>(cfg_.max_range_mm)) : 0.0f;
  const float x0 = o.x + reach * axis.x, y0 = o.y + reach * axis.y;
  const std::size_t padded = sample(raw, model, rays, x0, y0);
  double a = 0.0, b = 0.0, cc = 0.0, band = 0.0;
  FloorPlane why;
  if (!solve(padded, a, b, cc, band, why)) return why;
  InlierSpread s = inlier_spread(
      {xs_.data(), ys_.data(), zs_.data(), padded},
      {static_cast<float>(a), static_cast<float>(b), static_cast<float>(cc), static_cast<float>(band)});
  const std::uint32_t n = s.n;
  const double c = cc - a * x0 - b * y0;
  s.mean_x = s.mean_x / n + x0;
  s.mean_y = s.mean_y / n + y0;
  if (s.max_x - s.min_x < cfg_.min_spread_mm || s.max_y - s.min_y < cfg_.min_spread_mm)
    return fallback_plane(FloorFallback::kConcentrated, n);
  const double tilt_deg = std::atan(std::sqrt(a * a + b * b)) * 180.0 / std::numbers::pi;
  const bool tilted = tilt_deg > cfg_.max_tilt_deg;
  if (tilted || std::fabs(a * s.mean_x + b * s.mean_y + c) > cfg_.max_offset_mm) {
    found_ = {static_cast<float>(a), static_cast<float>(b), static_cast<float>(c), true, n, 0.0f};
    return fallback_plane(tilted ? FloorFallback::kTiltedTooFar : FloorFallback::kOffsetTooFar, n);
  }
  FloorPlane plane;
  plane.a = static_cast<float>(a);
  plane.b = static_cast<float>(b);
  plane.c_mm = static_cast<float>(c);
  plane.fitted = true;
  plane.points = n;
  plane.rms_mm = static_cast<float>(std::sqrt(s.ss / n));
  return plane;
}

}  // namespace kp
