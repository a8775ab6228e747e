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

namespace {

// The samples in camera terms: per usable sample the true and measured inverse optical depth and ray
// tangent, and the true depth.
struct CameraSamples {
  std::vector<double> inv_t, inv_m, tan_t, tan_m, depth_t;
};

CameraSamples camera_samples(const MountConfig& mount, std::span<const CalibrationSample> samples,
                             double radius_mm, double slice_height_mm) {
  const Eigen::Matrix3d rt = mount_rotation(mount).transpose();
  const Eigen::Vector3d t = mount_translation(mount);
  // optical depth of the nearest surface point, and the ray tangent, of a robot-frame centre
  auto camera = [&](double x, double y, double& depth, double& tangent) {
    const Eigen::Vector3d c = rt * (Eigen::Vector3d(x, y, slice_height_mm) - t);
    depth = -c.z() * (1.0 - radius_mm / c.norm());
    tangent = c.x() / -c.z();
  };
  CameraSamples cs;
  for (const CalibrationSample& s : samples) {
    double dt, dm, tt, tm;
    camera(s.true_x_mm, s.true_y_mm, dt, tt);
    camera(s.measured_x_mm, s.measured_y_mm, dm, tm);
    if (!(dt > 100.0 && dm > 100.0)) continue;  // behind or at the sensor: not a usable sample
    cs.inv_t.push_back(1.0 / dt);
    cs.inv_m.push_back(1.0 / dm);
    cs.tan_t.push_back(tt);
    cs.tan_m.push_back(tm);
    cs.depth_t.push_back(dt);
  }
  return cs;
}

// tan_m = (cx - cx_n) / f_n + (f / f_n) tan, plus e / D for a sideways error e of the robot's placement (it
// shifts near elements' bearings most); the focal length only with bearings spread over 10 degrees. Returns
// the ray line (slope f / f_n, intercept (cx - cx_n) / f_n) and the placement error e (mm).
Line fit_rays(const CameraSamples& cs, double& placement_mm) {
  const auto [tmin, tmax] = std::minmax_element(cs.tan_t.begin(), cs.tan_t.end());
  const bool with_focal = *tmax - *tmin >= 0.18;
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < cs.tan_t.size(); ++i) {
    const Eigen::Vector3d row(1.0, with_focal ? cs.tan_t[i] : 0.0, cs.inv_t[i]);
    ata += row * row.transpose();
    atb += row * (cs.tan_m[i] - cs.tan_t[i]);
  }
  if (!with_focal) ata(1, 1) = 1.0;  // the focal term left out: its coefficient stays 0
  const Eigen::Vector3d sol = ata.ldlt().solve(atb);
  placement_mm = sol[2];
  return {1.0 + sol[1], sol[0], sol.allFinite()};
}

// The depth and lateral errors before and as predicted after: each sample's raw value and ray re-derived
// with both constant sets.
void residuals(const CameraSamples& cs, const DeviceConstants& nominal, DeviceCalibration& out) {
  const double s10 = 10.0 * nominal.depth_scale_cm;
  std::vector<double> range_before, range_after, lat_before, lat_after;
  for (std::size_t i = 0; i < cs.depth_t.size(); ++i) {
    const double dm = 1.0 / cs.inv_m[i], dt = cs.depth_t[i];
    const double raw = nominal.depth_offset_raw - s10 / dm;
    const double dc = 10.0 * out.device.depth_scale_cm / (out.device.depth_offset_raw - raw);
    const double tc =
        (cs.tan_m[i] * nominal.focal_px + nominal.cx_px - out.device.cx_px) / out.device.focal_px -
        out.placement_error_mm * cs.inv_t[i];
    range_before.push_back(dm - dt);
    range_after.push_back(dc - dt);
    lat_before.push_back((cs.tan_m[i] - cs.tan_t[i]) * dt);
    lat_after.push_back((tc - cs.tan_t[i]) * dt);
  }
  out.range_rms_before_mm = rms(range_before);
  out.range_rms_after_mm = rms(range_after);
  out.lateral_rms_before_mm = rms(lat_before);
  out.lateral_rms_after_mm = rms(lat_after);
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
  const CameraSamples cs = camera_samples(mount, samples, radius_mm, slice_height_mm);
  out.samples = static_cast<int>(cs.depth_t.size());
  if (cs.depth_t.size() < 3) {
    out.error = message("%zu elements in front of the sensor: at least 3 are needed", cs.depth_t.size());
    return out;
  }
  const auto [dmin, dmax] = std::minmax_element(cs.depth_t.begin(), cs.depth_t.end());
  if (*dmax < 1.8 * *dmin) {
    out.error = message(
        "elements span %.0f-%.0f mm of depth: the far ones must be at least 1.8 times "
        "as far as the near ones",
        *dmin, *dmax);
    return out;
  }
  // 1 / D_m = (s / s_n) / D - (o - o_n) / (10 s_n)
  const Line depth_line = fit_line(cs.inv_t, cs.inv_m);
  const double s10 = 10.0 * nominal.depth_scale_cm;
  const double scale = depth_line.slope, offset = -depth_line.intercept * s10;
  double placement_mm = 0.0;
  const Line ray_line = fit_rays(cs, placement_mm);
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
  residuals(cs, nominal, out);
  out.ok = true;
  return out;
}

}  // namespace kp
