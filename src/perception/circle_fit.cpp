// Circle fits: algebraic (paper section 4.3, normal equations), geometric and known-radius Gauss-Newton.
#include "kp/circle_fit.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include "kp/simd.hpp"

namespace kp {

void centroid(std::span<const Point2f> pts, double& mx, double& my) {
  mx = 0.0;
  my = 0.0;
  if (pts.empty()) return;
  // four points at a time in double lanes (two serial sums would wait on each add)
  using simd::D4;
  D4 sx = {}, sy = {};
  const std::size_t n = pts.size();
  std::size_t i = 0;
  for (; i + 4 <= n; i += 4) {
    simd::V8 v;  // x0 y0 x1 y1 x2 y2 x3 y3
    simd::load(pts.data() + i, v);
    D4 x, y;
    simd::points_to_doubles(v, x, y);
    sx += x;
    sy += y;
  }
  mx = (sx[0] + sx[1]) + (sx[2] + sx[3]);
  my = (sy[0] + sy[1]) + (sy[2] + sy[3]);
  for (; i < n; ++i) {
    mx += pts[i].x;
    my += pts[i].y;
  }
  mx /= static_cast<double>(n);
  my /= static_cast<double>(n);
}

double circle_rms(std::span<const Point2f> pts, double cx, double cy, double r) {
  if (pts.empty()) return 0.0;
  // four points at a time in double lanes (the square roots dominate: four of them go at once), the rest one
  // by one; the lanes are added at the end
  using simd::D4;
  const D4 zero = {};
  const D4 vcx = zero + cx, vcy = zero + cy, vr = zero + r;
  D4 ss4 = zero;
  const std::size_t n = pts.size();
  std::size_t i = 0;
  for (; i + 4 <= n; i += 4) {
    simd::V8 v;  // x0 y0 x1 y1 x2 y2 x3 y3
    simd::load(pts.data() + i, v);
    D4 dx, dy;
    simd::points_to_doubles(v, dx, dy);
    dx -= vcx;
    dy -= vcy;
    const D4 e = simd::sqrt(dx * dx + dy * dy) - vr;
    ss4 += e * e;
  }
  double ss = (ss4[0] + ss4[1]) + (ss4[2] + ss4[3]);
  for (; i < n; ++i) {
    const double dx = pts[i].x - cx, dy = pts[i].y - cy;
    const double e = std::sqrt(dx * dx + dy * dy) - r;
    ss += e * e;
  }
  return std::sqrt(ss / static_cast<double>(n));
}

CircleFit fit_circle_algebraic(std::span<const Point2f> pts) {
  CircleFit f;
  if (pts.size() < 3) return f;
  double mx = 0.0, my = 0.0;
  centroid(pts, mx, my);
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  for (const Point2f& p : pts) {
    const double x = p.x - mx, y = p.y - my;
    const Eigen::Vector3d row(1.0, -x, -y);
    ata.noalias() += row * row.transpose();
    atb.noalias() += row * (-(x * x + y * y));
  }
  Eigen::LDLT<Eigen::Matrix3d> ldlt(ata);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return f;
  const Eigen::Vector3d s = ldlt.solve(atb);
  const double xm = s(1) / 2.0, ym = s(2) / 2.0;
  const double r2 = xm * xm + ym * ym - s(0);
  if (!s.allFinite() || r2 <= 0.0 || ata.determinant() <= 1e-9 * ata.norm()) return f;
  f.cx = xm + mx;
  f.cy = ym + my;
  f.r = std::sqrt(r2);
  f.rms = circle_rms(pts, f.cx, f.cy, f.r);
  f.ok = true;
  return f;
}

CircleFit fit_circle_geometric(std::span<const Point2f> pts, const CircleFit& init, int iterations) {
  CircleFit f = init;
  f.ok = false;
  if (pts.size() < 3 || !init.ok) return f;
  for (int it = 0; it < iterations; ++it) {
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jte = Eigen::Vector3d::Zero();
    for (const Point2f& p : pts) {
      const double dx = p.x - f.cx, dy = p.y - f.cy;
      const double dist = std::sqrt(dx * dx + dy * dy);
      if (dist < 1e-9) continue;
      const Eigen::Vector3d j(-dx / dist, -dy / dist, -1.0);  // d(dist - r) / d(cx, cy, r)
      const double e = dist - f.r;
      jtj.noalias() += j * j.transpose();
      jte.noalias() += j * e;
    }
    jtj.diagonal().array() += 1e-6 * (1.0 + jtj.diagonal().array());  // light damping
    const Eigen::Vector3d step = jtj.ldlt().solve(-jte);
    if (!step.allFinite()) return f;
    f.cx += step(0);
    f.cy += step(1);
    f.r += step(2);
    if (step.norm() < 1e-4) break;
  }
  f.rms = circle_rms(pts, f.cx, f.cy, f.r);
  f.ok = std::isfinite(f.r) && f.r > 0.0;
  return f;
}

namespace {

using simd::V8;

// Gauss-Newton normal equations of the known-radius fit at centre (cx, cy), 8 points at a time in float
// relative to the centre (dx, dy stay within a few hundred mm, so float keeps them to a micrometre).
struct KnownRadiusSums {
  double xx = 0, xy = 0, yy = 0, ex = 0, ey = 0;
};

KnownRadiusSums known_radius_sums(std::span<const Point2f> pts, double cx, double cy, double radius) {
  const V8 zero = {};
  const V8 vcx = zero + static_cast<float>(cx), vcy = zero + static_cast<float>(cy),
           vr = zero + static_cast<float>(radius), tiny = zero + 1e-9f, one = zero + 1.0f;
  const V8 lane = {0.0f, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f, 7.0f};
  V8 sxx = zero, sxy = zero, syy = zero, sex = zero, sey = zero;
  const std::size_t n = pts.size();
  static_assert(sizeof(Point2f) == 8);
  for (std::size_t i = 0; i < n; i += 8) {
    // eight points: two loads and a de-interleave; the last ones from a copy padded with zeros
    Point2f tail[8] = {};
    const Point2f* at = pts.data() + i;
    if (i + 8 > n) at = static_cast<const Point2f*>(std::memcpy(tail, at, (n - i) * sizeof(Point2f)));
    V8 a, b, px, py;
    simd::load(at, a);
    simd::load(at + 4, b);
    simd::deinterleave(a, b, px, py);
    const V8 valid = simd::select(lane < static_cast<float>(n - i), one, zero);
    const V8 dx = px - vcx, dy = py - vcy;
    const V8 dist = simd::sqrt(dx * dx + dy * dy);
    const V8 w = simd::select(dist < tiny, zero, valid);  // a point at the centre has no direction
    const V8 inv = w / simd::select(dist < tiny, one, dist);
    const V8 ux = dx * inv, uy = dy * inv, e = (dist - vr) * w;
    sxx += ux * ux;
    sxy += ux * uy;
    syy += uy * uy;
    sex -= ux * e;
    sey -= uy * e;
  }
  KnownRadiusSums out;
  for (int k = 0; k < 8; ++k) {
    out.xx += sxx[k];
    out.xy += sxy[k];
    out.yy += syy[k];
    out.ex += sex[k];
    out.ey += sey[k];
  }
  return out;
}

}  // namespace

CircleFit fit_circle_known_radius(std::span<const Point2f> pts, double radius, double cx0, double cy0,
                                  int iterations) {
  CircleFit f;
  f.cx = cx0;
  f.cy = cy0;
  f.r = radius;
  if (pts.size() < 2) return f;
  for (int it = 0; it < iterations; ++it) {
    const KnownRadiusSums s = known_radius_sums(pts, f.cx, f.cy, radius);
    Eigen::Matrix2d jtj;
    jtj << s.xx + 1e-6, s.xy, s.xy, s.yy + 1e-6;
    const Eigen::Vector2d jte(s.ex, s.ey);
    const Eigen::Vector2d step = jtj.ldlt().solve(-jte);
    if (!step.allFinite()) return f;
    f.cx += step(0);
    f.cy += step(1);
    // converged: the float sums put a floor of ~1e-4 mm under the steps (a far pawn's fit wandered there for
    // all its iterations); a micrometre is far below anything the detections carry
    if (step.norm() < 1e-3) break;
  }
  f.rms = circle_rms(pts, f.cx, f.cy, f.r);
  f.ok = true;
  return f;
}

namespace {

// Sums of one segment's points in the frame across / along the line of sight, for a total least squares
// line: its squared residuals are n times the smaller eigenvalue of the points' covariance.
struct LineSums {
  double n = 0, l = 0, a = 0, ll = 0, aa = 0, la = 0;
  void add(double pl, double pa, double sign) {
    n += sign;
    l += sign * pl;
    a += sign * pa;
    ll += sign * pl * pl;
    aa += sign * pa * pa;
    la += sign * pl * pa;
  }
  void merge(const LineSums& o) { n += o.n, l += o.l, a += o.a, ll += o.ll, aa += o.aa, la += o.la; }
  void subtract(const LineSums& o) { n -= o.n, l -= o.l, a -= o.a, ll -= o.ll, aa -= o.aa, la -= o.la; }
  double squared_residuals() const {
    if (n < 2) return 0.0;
    const double ml = l / n, ma = a / n;
    const double cll = ll / n - ml * ml, caa = aa / n - ma * ma, cla = la / n - ml * ma;
    const double half = 0.5 * (cll + caa), d = std::sqrt(0.25 * (cll - caa) * (cll - caa) + cla * cla);
    return std::max(0.0, n * (half - d));
  }
};

}  // namespace

double two_faces_rms(std::span<const Point2f> pts, double ux, double uy, int min_side) {
  constexpr int kBins = 32;  // candidate corners: the bin boundaries across
  constexpr std::size_t kMaxPoints = 96;
  const std::size_t n = pts.size();
  const auto side = static_cast<double>(std::max(2, min_side));
  if (static_cast<double>(n) < 2.0 * side) return 0.0;
  // every stride-th point (the fit's cost, not its accuracy, grows with them)
  const std::size_t stride = std::max<std::size_t>(1, n / kMaxPoints);
  double lo = 1e300, hi = -1e300;
  for (std::size_t k = 0; k < n; k += stride) {
    const double l = -uy * pts[k].x + ux * pts[k].y;
    lo = std::min(lo, l);
    hi = std::max(hi, l);
  }
  // each point's (across, along) the line of sight summed into its bin
  std::array<LineSums, kBins> bins{};
  const double scale = hi > lo ? kBins / (hi - lo) : 0.0;
  LineSums all;
  for (std::size_t k = 0; k < n; k += stride) {
    const Point2f& p = pts[k];
    const double l = -uy * p.x + ux * p.y, a = ux * p.x + uy * p.y;
    const int b = std::min(kBins - 1, static_cast<int>((l - lo) * scale));
    bins[static_cast<std::size_t>(b)].add(l - lo, a, 1.0);
    all.add(l - lo, a, 1.0);
  }
  double best = all.squared_residuals();  // one face
  LineSums left;
  for (std::size_t b = 0; b + 1 < bins.size(); ++b) {
    left.merge(bins[b]);
    LineSums right = all;
    right.subtract(left);
    if (left.n >= side && right.n >= side)
      best = std::min(best, left.squared_residuals() + right.squared_residuals());
  }
  return std::sqrt(best / all.n);
}

}  // namespace kp
