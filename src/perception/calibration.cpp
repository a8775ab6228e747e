// Per-device depth calibration: two straight-line fits (inverse depth, ray tangent) over known elements.
#include "kp/calibration.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <string>
#include <vector>

namespace kp {

namespace {
// A failure message (the stage has no formatting library: Eigen is its only dependency).
[[gnu::format(printf, 1, 2)]] std::string message(const char* format, ...) {
  char buf[256];
  std::va_list args;
  va_start(args, format);
  std::vsnprintf(buf, sizeof buf, format, args);
  va_end(args);
  return buf;
}
}  // namespace

namespace {

struct Line {
  double slope = 1.0, intercept = 0.0;
  bool ok = false;
};

// Least-squares y = slope x + intercept.
Line fit_line(const std::vector<double>& x, const std::vector<double>& y) {
  const auto n = static_cast<double>(x.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sx += x[i];
    sy += y[i];
    sxx += x[i] * x[i];
    sxy += x[i] * y[i];
  }
  const double det = n * sxx - sx * sx;
  Line l;
  if (!(std::fabs(det) > 1e-30)) return l;
  l.slope = (n * sxy - sx * sy) / det;
  l.intercept = (sy - l.slope * sx) / n;
  l.ok = std::isfinite(l.slope) && std::isfinite(l.intercept);
  return l;
}

double rms(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return v.empty() ? 0.0 : std::sqrt(s / static_cast<double>(v.size()));
}

}  // namespace

DeviceCalibration calibrate_device(const DeviceConstants& nominal, const MountConfig& mount,
                                   std::span<const CalibrationSample> samples, double radius_mm,
                                   double slice_height_mm) {
  DeviceCalibration out;
  out.device = nominal;
  out.samples = static_cast<int>(samples.size());
  if (samples.size() < 3) {
    out.error = message("%zu matched elements: at least 3 are needed", samples.size());
    return out;
  }
  const Eigen::Matrix3d rt = mount_rotation(mount).transpose();
  const Eigen::Vector3d t = mount_translation(mount);
  // optical depth of the nearest surface point, and the ray tangent, of a robot-frame centre
  auto camera = [&](double x, double y, double& depth, double& tangent) {
    const Eigen::Vector3d c = rt * (Eigen::Vector3d(x, y, slice_height_mm) - t);
    depth = -c.z() * (1.0 - radius_mm / c.norm());
    tangent = c.x() / -c.z();
  };
  std::vector<double> inv_t, inv_m, tan_t, tan_m, depth_t;
  for (const CalibrationSample& s : samples) {
    double dt, dm, tt, tm;
    camera(s.true_x_mm, s.true_y_mm, dt, tt);
    camera(s.measured_x_mm, s.measured_y_mm, dm, tm);
    if (!(dt > 100.0 && dm > 100.0)) continue;  // behind or at the sensor: not a usable sample
    inv_t.push_back(1.0 / dt);
    inv_m.push_back(1.0 / dm);
    tan_t.push_back(tt);
    tan_m.push_back(tm);
    depth_t.push_back(dt);
  }
  out.samples = static_cast<int>(depth_t.size());
  if (depth_t.size() < 3) {
    out.error = message("%zu elements in front of the sensor: at least 3 are needed", depth_t.size());
    return out;
  }
  const auto [dmin, dmax] = std::minmax_element(depth_t.begin(), depth_t.end());
  if (*dmax < 1.8 * *dmin) {
    out.error = message(
        "elements span %.0f-%.0f mm of depth: the far ones must be at least 1.8 times "
        "as far as the near ones",
        *dmin, *dmax);
    return out;
  }
  // 1 / D_m = (s / s_n) / D - (o - o_n) / (10 s_n)
  const Line depth_line = fit_line(inv_t, inv_m);
  const double s10 = 10.0 * nominal.depth_scale_cm;
  const double scale = depth_line.slope, offset = -depth_line.intercept * s10;
  // tan_m = (cx - cx_n) / f_n + (f / f_n) tan, plus e / D for a sideways error e of the robot's placement
  // (it shifts near elements' bearings most); the focal length only with bearings spread over 10 degrees
  const auto [tmin, tmax] = std::minmax_element(tan_t.begin(), tan_t.end());
  const bool with_focal = *tmax - *tmin >= 0.18;
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < tan_t.size(); ++i) {
    const Eigen::Vector3d row(1.0, with_focal ? tan_t[i] : 0.0, inv_t[i]);
    ata += row * row.transpose();
    atb += row * (tan_m[i] - tan_t[i]);
  }
  if (!with_focal) ata(1, 1) = 1.0;  // the focal term left out: its coefficient stays 0
  const Eigen::Vector3d sol = ata.ldlt().solve(atb);
  Line ray_line{1.0 + sol[1], sol[0], sol.allFinite()};
  const double placement_mm = sol[2];
  if (!depth_line.ok || !ray_line.ok) {
    out.error = "degenerate samples";
    return out;
  }
  if (std::fabs(scale - 1.0) > 0.05 || std::fabs(offset) > 10.0 || std::fabs(ray_line.slope - 1.0) > 0.05 ||
      std::fabs(ray_line.intercept * nominal.focal_px) > 20.0) {
    out.error = message(
        "implausible correction (depth scale x%.4f, offset %+.2f raw, focal x%.4f, principal point "
        "%+.1f px): are the elements where the file says, and the pose right?",
        scale, offset, ray_line.slope, ray_line.intercept * nominal.focal_px);
    return out;
  }
  out.device.depth_scale_cm = nominal.depth_scale_cm * scale;
  out.device.depth_offset_raw = nominal.depth_offset_raw + offset;
  out.device.focal_px = nominal.focal_px * ray_line.slope;
  out.device.cx_px = nominal.cx_px + ray_line.intercept * nominal.focal_px;
  out.placement_error_mm = placement_mm;

  // errors before and as predicted after: re-derive each sample's raw value and ray with both constant sets
  std::vector<double> range_before, range_after, lat_before, lat_after;
  for (std::size_t i = 0; i < depth_t.size(); ++i) {
    const double dm = 1.0 / inv_m[i], dt = depth_t[i];
    const double raw = nominal.depth_offset_raw - s10 / dm;
    const double dc = 10.0 * out.device.depth_scale_cm / (out.device.depth_offset_raw - raw);
    const double tc = (tan_m[i] * nominal.focal_px + nominal.cx_px - out.device.cx_px) / out.device.focal_px -
                      placement_mm * inv_t[i];
    range_before.push_back(dm - dt);
    range_after.push_back(dc - dt);
    lat_before.push_back((tan_m[i] - tan_t[i]) * dt);
    lat_after.push_back((tc - tan_t[i]) * dt);
  }
  out.range_rms_before_mm = rms(range_before);
  out.range_rms_after_mm = rms(range_after);
  out.lateral_rms_before_mm = rms(lat_before);
  out.lateral_rms_after_mm = rms(lat_after);
  out.ok = true;
  return out;
}

}  // namespace kp
