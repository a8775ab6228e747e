// Station extrinsics: a weighted SVD rigid transform on the landmarks, refined by the floor plane.
#include "kp/station_fit.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "kp/dump_reader.hpp"

namespace kp {

namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

// Pitch, roll, yaw and position of the camera a transform describes.
void describe(StationFit& f) {
  const Eigen::Matrix3d& r = f.camera_to_field.rotation;
  const Eigen::Vector3d axis = r * Eigen::Vector3d(0.0, 0.0, -1.0);  // the camera looks along -Z
  const Eigen::Vector3d right = r * Eigen::Vector3d::UnitX();
  f.pitch_deg = std::asin(std::clamp(-axis.z(), -1.0, 1.0)) * kDegPerRad;
  f.yaw_deg = std::atan2(axis.y(), axis.x()) * kDegPerRad;
  f.roll_deg =
      std::asin(std::clamp(-right.z(), -1.0, 1.0)) * kDegPerRad;  // the right side down: left side up
  f.x_mm = f.camera_to_field.translation.x();
  f.y_mm = f.camera_to_field.translation.y();
  f.height_mm = f.camera_to_field.translation.z();
}

// Where a landmark's pixel ray meets the plane at its height above the floor (camera frame): its depth
// noise out of the way (at 3 m the Kinect's is ~25 mm, 2 px of the pixel ~11 mm). The measured point if the
// ray runs along the floor.
Eigen::Vector3d on_floor(const Eigen::Vector3d& measured, const Landmark& l, const PlaneFit& floor) {
  const Eigen::Vector3d n(floor.nx, floor.ny, floor.nz);
  const Eigen::Vector3d ray = measured / std::max(1.0, -measured.z());  // (x, y, -1) of the pixel
  const double along = n.dot(ray);
  if (std::fabs(along) < 1e-3) return measured;
  return ray * ((l.z_mm - floor.distance_mm) / along);  // n . p + distance = z
}

// The tilt turned so that the floor's normal is up, the height the floor's distance; then the yaw and the
// position solved again in the plane (2-D weighted Kabsch) on the landmarks put where their rays meet it.
RigidTransform refine_by_floor(const RigidTransform& t, const PlaneFit& floor, std::span<const Landmark> lm,
                               std::span<const Eigen::Vector3d> measured, std::span<const double> w) {
  std::vector<Eigen::Vector3d> cam;
  for (std::size_t i = 0; i < lm.size(); ++i) cam.push_back(on_floor(measured[i], lm[i], floor));
  const Eigen::Vector3d n(floor.nx, floor.ny, floor.nz);
  const Eigen::Matrix3d level =
      Eigen::Quaterniond::FromTwoVectors(t.rotation * n, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
      t.rotation;
  // in the plane: rotate the levelled points a = level p about z and shift them onto the landmarks
  Eigen::Vector2d ca = Eigen::Vector2d::Zero(), cq = Eigen::Vector2d::Zero();
  double sw = 0.0;
  for (std::size_t i = 0; i < lm.size(); ++i) {
    ca += w[i] * (level * cam[i]).head<2>();
    cq += w[i] * Eigen::Vector2d(lm[i].x_mm, lm[i].y_mm);
    sw += w[i];
  }
  ca /= sw;
  cq /= sw;
  double s_cos = 0.0, s_sin = 0.0;  // the angle maximising sum w (q - cq) . R(a - ca)
  for (std::size_t i = 0; i < lm.size(); ++i) {
    const Eigen::Vector2d a = (level * cam[i]).head<2>() - ca,
                          q = Eigen::Vector2d(lm[i].x_mm, lm[i].y_mm) - cq;
    s_cos += w[i] * a.dot(q);
    s_sin += w[i] * (a.x() * q.y() - a.y() * q.x());
  }
  const double yaw = std::atan2(s_sin, s_cos);
  RigidTransform out;
  out.rotation = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * level;
  const Eigen::Vector2d txy = cq - Eigen::Rotation2Dd(yaw).toRotationMatrix() * ca;
  out.translation = {txy.x(), txy.y(), floor.distance_mm};
  return out;
}

// A landmark's pixel as the transform t (camera -> field) and the device's constants predict it.
Eigen::Vector2d predicted_pixel(const RigidTransform& t, const DeviceConstants& d, const Landmark& l) {
  const Eigen::Vector3d p =
      t.rotation.transpose() * (Eigen::Vector3d(l.x_mm, l.y_mm, l.z_mm) - t.translation);
  const double depth = std::max(1.0, -p.z());
  const double col = d.cx_px + d.focal_px * p.x() / depth;
  return {d.mirrored ? kWidth - 1 - col : col, d.cy_px - d.focal_px * p.y() / depth};
}

// The yaw and the position on the field that bring the landmarks' predicted pixels nearest to the clicked
// ones (Gauss-Newton on the pixel residuals, the tilt and the height kept): what errs is the pixel, 1 px
// being 1 / f of a radian in yaw at any range.
RigidTransform refine_by_pixels(const RigidTransform& t, const DeviceConstants& d,
                                std::span<const Landmark> lm, std::span<const double> w) {
  RigidTransform cur = t;
  const auto moved = [&](const Eigen::Vector3d& step) {  // (yaw, x, y)
    RigidTransform m = cur;
    m.rotation = Eigen::AngleAxisd(step.x(), Eigen::Vector3d::UnitZ()).toRotationMatrix() * cur.rotation;
    m.translation += Eigen::Vector3d(step.y(), step.z(), 0.0);
    return m;
  };
  for (int iter = 0; iter < 10; ++iter) {
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < lm.size(); ++i) {
      if (w[i] <= 0.0) continue;  // (rejected)
      const Eigen::Vector2d at = predicted_pixel(cur, d, lm[i]);
      const Eigen::Vector2d r = at - Eigen::Vector2d(lm[i].u_px, lm[i].v_px);
      Eigen::Matrix<double, 2, 3> j;
      for (int k = 0; k < 3; ++k) {
        Eigen::Vector3d step = Eigen::Vector3d::Zero();
        step[k] = k == 0 ? 1e-6 : 1e-3;
        j.col(k) = (predicted_pixel(moved(step), d, lm[i]) - at) / step[k];
      }
      jtj += j.transpose() * j;
      jtr += j.transpose() * r;
    }
    const Eigen::Vector3d step = -jtj.ldlt().solve(jtr);
    if (!step.allFinite()) break;
    cur = moved(step);
    if (std::fabs(step.x()) < 1e-9 && step.tail<2>().norm() < 1e-4) break;
  }
  return cur;
}

}  // namespace

RigidTransform weighted_rigid_transform(std::span<const Eigen::Vector3d> from,
                                        std::span<const Eigen::Vector3d> to, std::span<const double> w) {
  Eigen::Vector3d cf = Eigen::Vector3d::Zero(), ct = Eigen::Vector3d::Zero();
  double sw = 0.0;
  for (std::size_t i = 0; i < from.size(); ++i) {
    cf += w[i] * from[i];
    ct += w[i] * to[i];
    sw += w[i];
  }
  RigidTransform out;
  if (sw <= 0.0) return out;
  cf /= sw;
  ct /= sw;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < from.size(); ++i) h += w[i] * (from[i] - cf) * (to[i] - ct).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0.0 ? -1.0 : 1.0;  // no reflection
  out.rotation = svd.matrixV() * d * svd.matrixU().transpose();
  out.translation = ct - out.rotation * cf;
  return out;
}

bool landmark_camera_point(const std::uint16_t* raw, const DepthModel& model, const Landmark& l,
                           Eigen::Vector3d& out) {
  const int u0 = static_cast<int>(std::lround(l.u_px)), v0 = static_cast<int>(std::lround(l.v_px));
  std::array<std::uint16_t, 25> vals{};
  std::size_t n = 0;
  for (int v = v0 - 2; v <= v0 + 2; ++v)
    for (int u = u0 - 2; u <= u0 + 2; ++u) {
      if (u < 0 || u >= kWidth || v < 0 || v >= kHeight) continue;
      const std::uint16_t r = raw[v * kWidth + u];
      if (model.depth_mm(r) > 0.0f) vals[n++] = r;
    }
  if (n < 5) return false;
  std::nth_element(vals.begin(), vals.begin() + static_cast<std::ptrdiff_t>(n / 2),
                   vals.begin() + static_cast<std::ptrdiff_t>(n));
  const double depth = model.depth_mm(vals[n / 2]);
  const DeviceConstants& c = model.constants();
  const double col = c.mirrored ? (kWidth - 1 - l.u_px) : l.u_px;
  out = {depth * (col - c.cx_px) / c.focal_px, -depth * (l.v_px - c.cy_px) / c.focal_px, -depth};
  return true;
}

StationFit fit_station(std::span<const Landmark> landmarks, std::span<const Eigen::Vector3d> cam,
                       const std::vector<Vec3f>& floor_points, const DeviceConstants& device,
                       const MountFitConfig& floor_cfg, double reject_min_mm) {
  StationFit f;
  const std::size_t n = landmarks.size();
  if (n < 4 || cam.size() != n) {
    f.error = "at least 4 landmarks with a depth are needed";
    return f;
  }
  std::vector<Eigen::Vector3d> field;
  std::vector<double> w;  // (0 for a rejected landmark)
  for (std::size_t i = 0; i < n; ++i) {
    field.emplace_back(landmarks[i].x_mm, landmarks[i].y_mm, landmarks[i].z_mm);
    w.push_back(1.0 / std::max(1.0, cam[i].squaredNorm()));  // 1 / d^2
  }
  f.floor = fit_floor_plane(floor_points, floor_cfg);
  f.rejected.assign(n, false);
  for (std::size_t kept = n;; --kept) {
    f.camera_to_field = weighted_rigid_transform(cam, field, w);
    if (f.floor.ok) {
      f.camera_to_field = refine_by_floor(f.camera_to_field, f.floor, landmarks, cam, w);
      f.camera_to_field = refine_by_pixels(f.camera_to_field, device, landmarks, w);
    }
    f.residual_mm.clear();
    for (std::size_t i = 0; i < n; ++i)
      f.residual_mm.push_back((f.camera_to_field.apply(cam[i]) - field[i]).norm());
    std::vector<double> kept_res;
    for (std::size_t i = 0; i < n; ++i)
      if (!f.rejected[i]) kept_res.push_back(f.residual_mm[i]);
    std::nth_element(kept_res.begin(), kept_res.begin() + static_cast<std::ptrdiff_t>(kept_res.size() / 2),
                     kept_res.end());
    const double limit = std::max(reject_min_mm, 3.0 * kept_res[kept_res.size() / 2]);
    std::size_t worst = n;
    for (std::size_t i = 0; i < n; ++i)
      if (!f.rejected[i] && f.residual_mm[i] > limit &&
          (worst == n || f.residual_mm[i] > f.residual_mm[worst]))
        worst = i;
    if (worst == n || kept <= 4) break;
    f.rejected[worst] = true;
    w[worst] = 0.0;
  }
  f.floor_refined = f.floor.ok;
  double sum = 0.0, count = 0.0;
  for (std::size_t i = 0; i < n; ++i)
    if (!f.rejected[i]) sum += f.residual_mm[i] * f.residual_mm[i], count += 1.0;
  f.rms_mm = std::sqrt(sum / count);
  describe(f);
  f.ok = true;
  return f;
}

bool read_landmarks(const std::string& path, std::vector<Landmark>& out, std::string& error) {
  toml::table t;
  try {
    t = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    error = fmt::format("{}:{}: {}", path, e.source().begin.line, e.description());
    return false;
  }
  out.clear();
  const toml::array* arr = t["landmark"].as_array();
  if (!arr) {
    error = fmt::format("{}: no [[landmark]] tables", path);
    return false;
  }
  for (const toml::node& n : *arr) {
    const toml::table* l = n.as_table();
    const auto num = [&](const char* key) { return l ? (*l)[key].value<double>() : std::nullopt; };
    const auto u = num("u_px"), v = num("v_px"), x = num("x_mm"), y = num("y_mm");
    const double z = num("z_mm").value_or(0.0);
    const std::size_t k = out.size() + 1;
    if (!u || !v || !x || !y) {
      error = fmt::format("{}: landmark {} needs u_px, v_px, x_mm and y_mm (numbers)", path, k);
      return false;
    }
    if (!(*u >= 0.0 && *u <= kWidth - 1 && *v >= 0.0 && *v <= kHeight - 1) || !std::isfinite(*x) ||
        !std::isfinite(*y) || !std::isfinite(z)) {
      error = fmt::format(
          "{}: landmark {}: pixel ({}, {}) outside the 640 x 480 image, or a position not "
          "finite",
          path, k, *u, *v);
      return false;
    }
    out.push_back({*u, *v, *x, *y, z});
  }
  return true;
}

bool calibrate_station_from_dump(const std::string& dir, std::span<const Landmark> landmarks,
                                 const DeviceConstants& device, const MountFitConfig& floor_cfg,
                                 StationFit& out, std::string& error) {
  DumpReader dump;
  if (!dump.open(dir, error)) return false;
  const DepthModel model(device);
  std::vector<std::uint16_t> raw(kPixels);
  std::vector<Vec3f> floor;
  std::vector<std::vector<Eigen::Vector3d>> seen(landmarks.size());
  const std::size_t stride = std::max<std::size_t>(
      1, (dump.depth_count() + floor_cfg.max_frames - 1) / std::max(floor_cfg.max_frames, 1));
  std::size_t depth_index = 0;
  for (const DumpEntry& e : dump.entries()) {
    if (e.kind != DumpEntry::Kind::kDepth || depth_index++ % stride != 0) continue;
    if (!DumpReader::read_depth(e, raw.data(), error)) return false;
    sample_camera_points(raw.data(), model, floor_cfg, floor);
    for (std::size_t i = 0; i < landmarks.size(); ++i) {
      Eigen::Vector3d p;
      if (landmark_camera_point(raw.data(), model, landmarks[i], p)) seen[i].push_back(p);
    }
  }
  std::vector<Eigen::Vector3d> cam;
  for (std::size_t i = 0; i < landmarks.size(); ++i) {
    if (seen[i].empty()) {
      error = fmt::format("landmark {} at pixel ({:.1f}, {:.1f}) has no depth in any frame of {}", i + 1,
                          landmarks[i].u_px, landmarks[i].v_px, dir);
      return false;
    }
    Eigen::Vector3d m;  // the median of each coordinate over the frames
    for (int a = 0; a < 3; ++a) {
      std::vector<double> v;
      for (const Eigen::Vector3d& p : seen[i]) v.push_back(p[a]);
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
      m[a] = v[v.size() / 2];
    }
    cam.push_back(m);
  }
  out = fit_station(landmarks, cam, floor, device, floor_cfg);
  return true;
}

}  // namespace kp
