// Circle fits: algebraic (paper section 4.3, normal equations), geometric and known-radius Gauss-Newton.
#include "kp/circle_fit.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace kp {

double circle_rms(std::span<const Point2f> pts, double cx, double cy, double r) {
  if (pts.empty()) return 0.0;
  double ss = 0.0;
  for (const Point2f& p : pts) {
    const double dx = p.x - cx, dy = p.y - cy;
    const double e = std::sqrt(dx * dx + dy * dy) - r;
    ss += e * e;
  }
  return std::sqrt(ss / static_cast<double>(pts.size()));
}

CircleFit fit_circle_algebraic(std::span<const Point2f> pts) {
  CircleFit f;
  if (pts.size() < 3) return f;
  double mx = 0.0, my = 0.0;
  for (const Point2f& p : pts) {
    mx += p.x;
    my += p.y;
  }
  mx /= static_cast<double>(pts.size());
  my /= static_cast<double>(pts.size());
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

CircleFit fit_circle_known_radius(std::span<const Point2f> pts, double radius, double cx0, double cy0,
                                  int iterations) {
  CircleFit f;
  f.cx = cx0;
  f.cy = cy0;
  f.r = radius;
  if (pts.size() < 2) return f;
  for (int it = 0; it < iterations; ++it) {
    Eigen::Matrix2d jtj = Eigen::Matrix2d::Zero();
    Eigen::Vector2d jte = Eigen::Vector2d::Zero();
    for (const Point2f& p : pts) {
      const double dx = p.x - f.cx, dy = p.y - f.cy;
      const double dist = std::sqrt(dx * dx + dy * dy);
      if (dist < 1e-9) continue;
      const Eigen::Vector2d j(-dx / dist, -dy / dist);
      jtj.noalias() += j * j.transpose();
      jte.noalias() += j * (dist - radius);
    }
    jtj.diagonal().array() += 1e-6;
    const Eigen::Vector2d step = jtj.ldlt().solve(-jte);
    if (!step.allFinite()) return f;
    f.cx += step(0);
    f.cy += step(1);
    if (step.norm() < 1e-4) break;
  }
  f.rms = circle_rms(pts, f.cx, f.cy, f.r);
  f.ok = true;
  return f;
}

}  // namespace kp
