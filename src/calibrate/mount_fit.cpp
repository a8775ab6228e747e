// calibrate --mount: RANSAC and weighted least squares for the floor plane, and the mount it implies.
#include "kp/mount_fit.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "kp/dump_reader.hpp"
#include "kp/mount.hpp"

namespace kp {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr int kAttempts = 3;  // RANSAC runs, each without the samples of a plane that was not the floor

// A plane n . p = -h with |n| = 1 and h >= 0 (the camera's optical centre on the side n points to).
struct Plane {
  Eigen::Vector3d n{0.0, 1.0, 0.0};
  double h = 0.0;
};

Eigen::Vector3d vec(const Vec3f& q) {
  return {q.x, q.y, q.z};
}

double residual(const Plane& p, const Vec3f& q) {
  return p.n.dot(vec(q)) + p.h;
}

// A sample is on the plane within 3 sigma of the depth noise at its depth, clamped to [min_band_mm,
// ransac_band_mm]: a plane tilted to take in the foot of a near wall gains little at short range, where the
// floor is sharp.
double band_at(const Vec3f& q, const MountFitConfig& c) {
  const double depth_m = -q.z * 1e-3;
  return std::clamp(3.0 * c.noise_at_1m_mm * depth_m * depth_m, c.min_band_mm, c.ransac_band_mm);
}

bool on_plane(const Plane& p, const Vec3f& q, const MountFitConfig& c) {
  return std::abs(residual(p, q)) < band_at(q, c);
}

// Turns n towards the camera; false if the result lies outside the cone about the camera's up axis.
bool orient(Eigen::Vector3d n, double h, double cos_cone, Plane& out) {
  if (h < 0.0) n = -n, h = -h;
  if (n.y() < cos_cone) return false;
  out = {n, h};
  return true;
}

// The plane through three samples; false if they are (nearly) on a line or it is outside the cone.
bool plane_through(const Vec3f& a, const Vec3f& b, const Vec3f& c, double cos_cone, Plane& out) {
  Eigen::Vector3d n = (vec(b) - vec(a)).cross(vec(c) - vec(a));
  const double len = n.norm();
  if (len < 1e-6) return false;
  n /= len;
  return orient(n, -n.dot(vec(a)), cos_cone, out);
}

// The hypothesis with the most scored samples within the band.
bool ransac(const std::vector<Vec3f>& scored, const MountFitConfig& c, Plane& best) {
  std::mt19937 rng(c.seed);
  std::uniform_int_distribution<std::size_t> pick(0, scored.size() - 1);
  const double cos_cone = std::cos(c.up_cone_deg * kDeg);
  std::size_t best_count = 0;
  for (int it = 0; it < c.ransac_iterations; ++it) {
    Plane p;
    if (!plane_through(scored[pick(rng)], scored[pick(rng)], scored[pick(rng)], cos_cone, p)) continue;
    std::size_t count = 0;
    for (const Vec3f& q : scored) count += on_plane(p, q, c) ? 1 : 0;
    if (count > best_count) best_count = count, best = p;
  }
  return best_count >= 3;
}

// One weighted least-squares pass over the samples on p (weights 1 / depth^4, depth in m): the normal is
// the weighted covariance's least eigenvector. False if fewer than three samples are on it.
bool refine_pass(const std::vector<Vec3f>& pts, const MountFitConfig& c, Plane& p) {
  double w_sum = 0.0;
  Eigen::Vector3d s1 = Eigen::Vector3d::Zero();
  Eigen::Matrix3d s2 = Eigen::Matrix3d::Zero();
  std::size_t n = 0;
  for (const Vec3f& q : pts) {
    if (!on_plane(p, q, c)) continue;
    const double depth_m = std::max(-q.z * 1e-3, 0.1);
    const double w = 1.0 / (depth_m * depth_m * depth_m * depth_m);
    const Eigen::Vector3d v = vec(q);
    w_sum += w;
    s1 += w * v;
    s2 += w * v * v.transpose();
    ++n;
  }
  if (n < 3) return false;
  const Eigen::Vector3d centre = s1 / w_sum;
  const Eigen::Matrix3d cov = s2 / w_sum - centre * centre.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  Eigen::Vector3d normal = eig.eigenvectors().col(0);  // eigenvalues in increasing order
  if (normal.dot(p.n) < 0.0) normal = -normal;         // keep the side the hypothesis had
  p.n = normal;
  p.h = -normal.dot(centre);
  return true;
}

// The samples on p, and their RMS distance from it (mm).
std::size_t inliers(const std::vector<Vec3f>& pts, const Plane& p, const MountFitConfig& c, double& rms_mm) {
  double sq = 0.0;
  std::size_t n = 0;
  for (const Vec3f& q : pts) {
    if (!on_plane(p, q, c)) continue;
    const double r = residual(p, q);
    sq += r * r, ++n;
  }
  rms_mm = n > 0 ? std::sqrt(sq / static_cast<double>(n)) : 0.0;
  return n;
}

// RANSAC's best plane refined by least squares; false if refining leaves the cone (RANSAC's hypothesis
// was a wall or a box side tilted into the cone by noise) or has too few samples.
bool refine(const std::vector<Vec3f>& points, const MountFitConfig& c, Plane& p) {
  for (int pass = 0; pass < c.refine_passes; ++pass) {
    if (!refine_pass(points, c, p)) return false;
  }
  return orient(p.n, p.h, std::cos(c.up_cone_deg * kDeg), p);
}

}  // namespace

void sample_camera_points(const std::uint16_t* raw, const DepthModel& model, const MountFitConfig& c,
                          std::vector<Vec3f>& out) {
  const int step = std::max(c.sample_step_px, 1);
  for (int v = 0; v < kHeight; v += step) {
    for (int u = 0; u < kWidth; u += step) {
      const Vec3f q = model.camera_point(u, v, raw[v * kWidth + u]);
      if (q.z < 0.0f && -q.z <= c.max_depth_mm) out.push_back(q);
    }
  }
}

PlaneFit fit_floor_plane(const std::vector<Vec3f>& points, const MountFitConfig& c) {
  PlaneFit fit;
  fit.samples = points.size();
  if (points.size() < 3) return fit;
  std::vector<Vec3f> scored;
  scored.reserve(c.ransac_scored);
  std::mt19937 rng(c.seed ^ 0x9e3779b9u);
  std::uniform_int_distribution<std::size_t> pick(0, points.size() - 1);
  for (std::size_t k = 0; k < c.ransac_scored; ++k) scored.push_back(points[pick(rng)]);
  // A plane that refines out of the cone is not the floor: its samples are set aside and RANSAC runs again.
  for (int attempt = 0; attempt < kAttempts; ++attempt) {
    Plane p;
    if (!ransac(scored, c, p)) return fit;
    if (refine(points, c, p)) {
      fit.inliers = inliers(points, p, c, fit.rms_mm);
      fit.nx = p.n.x(), fit.ny = p.n.y(), fit.nz = p.n.z();
      fit.distance_mm = p.h;
      fit.ok = fit.inliers >= c.min_inliers &&
               static_cast<double>(fit.inliers) >= c.min_floor_share * static_cast<double>(fit.samples);
      return fit;
    }
    std::erase_if(scored, [&](const Vec3f& q) { return on_plane(p, q, c); });
    if (scored.size() < 3) return fit;
  }
  return fit;
}

MountEstimate mount_from_plane(const PlaneFit& p) {
  MountEstimate m;
  m.ok = p.ok;
  m.plane = p;
  m.pitch_deg = std::asin(std::clamp(p.nz, -1.0, 1.0)) / kDeg;
  m.roll_deg = std::atan2(-p.nx, p.ny) / kDeg;
  m.height_mm = p.distance_mm;
  return m;
}

bool estimate_mount_from_dump(const std::string& dir, const DeviceConstants& d, const MountFitConfig& c,
                              MountEstimate& out, std::string& error) {
  DumpReader dump;
  if (!dump.open(dir, error)) return false;
  const DepthModel model(d);
  std::vector<std::uint16_t> raw(kPixels);
  std::vector<Vec3f> points;
  const std::size_t stride =
      std::max<std::size_t>(1, (dump.depth_count() + c.max_frames - 1) / std::max(c.max_frames, 1));
  std::size_t depth_index = 0;
  int frames = 0, accel = 0;
  double accel_sum = 0.0;
  for (const DumpEntry& e : dump.entries()) {
    if (e.kind == DumpEntry::Kind::kAccel) {
      AccelSample a;
      if (!DumpReader::read_accel(e, a, error)) return false;
      if (a.all_zero()) continue;
      accel_sum += gravity_pitch_deg(a.accel_y, a.accel_z);
      ++accel;
    } else if (e.kind == DumpEntry::Kind::kDepth && depth_index++ % stride == 0) {
      if (!DumpReader::read_depth(e, raw.data(), error)) return false;
      sample_camera_points(raw.data(), model, c, points);
      ++frames;
    }
  }
  out = mount_from_plane(fit_floor_plane(points, c));
  out.frames = frames;
  out.accel_samples = accel;
  out.accel_pitch_deg = accel > 0 ? accel_sum / accel : 0.0;
  if (!out.ok) {
    char text[200];
    std::snprintf(text, sizeof text,
                  "too little floor seen: %zu points on one plane of %zu samples in %d frames (need %zu and "
                  "%.0f %%)",
                  out.plane.inliers, out.plane.samples, frames, c.min_inliers, 100.0 * c.min_floor_share);
    out.error = text;
  }
  return true;
}

}  // namespace kp
