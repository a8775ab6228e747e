// Ray casting of floor, cylinders and boxes with the paper's depth model inverted: raw = offset - 10 scale /
// D.
#include "kp/scene_render.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

namespace kp {

float figure_top_mm(Figure f) {
  switch (f) {
    case Figure::kColumn:
      return 250.0f;
    case Figure::kChessKing:
      return 270.0f;
    case Figure::kQueen:
      return 245.0f;
    case Figure::kBlock:
      return 230.0f;
    case Figure::kPlate:
      return 260.0f;
  }
  return 250.0f;
}

void add_element(Scene& s, ElementClass c, float x, float y, Figure figure, float yaw) {
  const int id = static_cast<int>(s.truth.size());
  int pawns_below = 0;
  switch (c) {
    case ElementClass::kPawn:
      s.cylinders.push_back({x, y, 100.0f, 0.0f, 50.0f, id});
      s.truth.push_back({c, x, y, 50.0f});
      return;
    case ElementClass::kTwoPawns:
      s.cylinders.push_back({x, y, 100.0f, 0.0f, 100.0f, id});
      s.truth.push_back({c, x, y, 100.0f});
      return;
    case ElementClass::kKing:
      pawns_below = 0;
      break;
    case ElementClass::kKingOnPawn:
      pawns_below = 1;
      break;
    case ElementClass::kKingOnTwoPawns:
      pawns_below = 2;
      break;
    case ElementClass::kRobot:
      return;
  }
  const float b = 50.0f * static_cast<float>(pawns_below) + 50.0f;  // top of the king's own base
  s.cylinders.push_back({x, y, 100.0f, 0.0f, b, id});               // pawns below + the king's own base
  auto cyl = [&](float r, float z0, float z1) { s.cylinders.push_back({x, y, r, b + z0, b + z1, id}); };
  auto box = [&](float hx, float hy, float z0, float z1) {
    s.boxes.push_back({x, y, hx, hy, b + z0, b + z1, yaw, id});
  };
  switch (figure) {  // heights above the base's top
    case Figure::kColumn:
      cyl(40.0f, 0.0f, 150.0f);
      cyl(60.0f, 150.0f, 200.0f);
      break;
    case Figure::kChessKing:
      cyl(70.0f, 0.0f, 40.0f);
      cyl(50.0f, 40.0f, 100.0f);
      cyl(35.0f, 100.0f, 140.0f);
      cyl(55.0f, 140.0f, 165.0f);
      cyl(30.0f, 165.0f, 190.0f);
      box(6.0f, 6.0f, 190.0f, 220.0f);  // the cross
      box(25.0f, 6.0f, 200.0f, 212.0f);
      break;
    case Figure::kQueen:
      cyl(60.0f, 0.0f, 30.0f);
      cyl(30.0f, 30.0f, 120.0f);
      cyl(65.0f, 120.0f, 175.0f);
      cyl(15.0f, 175.0f, 195.0f);
      break;
    case Figure::kBlock:
      box(60.0f, 60.0f, 0.0f, 180.0f);
      break;
    case Figure::kPlate:
      box(80.0f, 10.0f, 0.0f, 210.0f);
      break;
  }
  s.truth.push_back({c, x, y, b + figure_top_mm(figure) - 50.0f});
}

namespace {

// Two crossing boxes and a cylinder in each corner: a box with its corners rounded to 50 mm.
void add_rounded_body(Scene& s, const RobotBody& body, int id) {
  const float x = body.x_mm, y = body.y_mm, yaw = body.yaw_rad, sx = body.size_x_mm, sy = body.size_y_mm,
              h = body.height_mm;
  const float r = 50.0f, c = std::cos(yaw), sn = std::sin(yaw);
  s.boxes.push_back({x, y, sx / 2, sy / 2 - r, 0.0f, h, yaw, id});
  s.boxes.push_back({x, y, sx / 2 - r, sy / 2, 0.0f, h, yaw, id});
  for (const float ax : {-1.0f, 1.0f}) {
    for (const float ay : {-1.0f, 1.0f}) {
      const float lx = ax * (sx / 2 - r), ly = ay * (sy / 2 - r);
      s.cylinders.push_back({x + c * lx - sn * ly, y + sn * lx + c * ly, r, 0.0f, h, id});
    }
  }
}

}  // namespace

void add_robot(Scene& s, const RobotBody& body) {
  const float x = body.x_mm, y = body.y_mm, yaw = body.yaw_rad, sx = body.size_x_mm, sy = body.size_y_mm,
              h = body.height_mm;
  const int id = static_cast<int>(s.truth.size());
  switch (body.shape) {
    case RobotShape::kBox:
      s.boxes.push_back({x, y, sx / 2, sy / 2, 0.0f, h, yaw, id});
      break;
    case RobotShape::kCylinder:
      s.cylinders.push_back({x, y, sx / 2, 0.0f, h, id});
      break;
    case RobotShape::kRounded:
      add_rounded_body(s, body, id);
      break;
    case RobotShape::kSkirted: {  // a wide base, a narrower body set back, an arm reaching forward
      const float c = std::cos(yaw), sn = std::sin(yaw);
      s.boxes.push_back({x, y, sx / 2, sy / 2, 0.0f, 120.0f, yaw, id});
      s.boxes.push_back({x - 0.15f * sx * c, y - 0.15f * sx * sn, 0.3f * sx, 0.4f * sy, 120.0f, h, yaw, id});
      s.boxes.push_back({x + 0.45f * sx * c, y + 0.45f * sx * sn, 0.2f * sx, 30.0f, 160.0f, 200.0f, yaw, id});
      break;
    }
  }
  s.cylinders.push_back({x, y, 40.0f, h, h + 80.0f, id});
  s.truth.push_back({ElementClass::kRobot, x, y, h + 80.0f});
}

void move_object(Scene& s, int index, float dx_mm, float dy_mm, float dyaw_rad) {
  TrueObject& t = s.truth[static_cast<std::size_t>(index)];
  const float c = std::cos(dyaw_rad), sn = std::sin(dyaw_rad);
  auto place = [&](float& x, float& y) {
    const float rx = x - t.x_mm, ry = y - t.y_mm;
    x = t.x_mm + dx_mm + c * rx - sn * ry;
    y = t.y_mm + dy_mm + sn * rx + c * ry;
  };
  for (SceneCylinder& cy : s.cylinders)
    if (cy.truth == index) place(cy.x_mm, cy.y_mm);
  for (SceneBox& b : s.boxes) {
    if (b.truth != index) continue;
    place(b.x_mm, b.y_mm);
    b.yaw_rad += dyaw_rad;
  }
  t.x_mm += dx_mm;
  t.y_mm += dy_mm;
}

void add_border_walls(Scene& s, float L, float W) {
  const float t = 22.0f, h = 70.0f;
  s.boxes.push_back({L / 2, -t / 2, L / 2 + t, t / 2, 0, h, 0});
  s.boxes.push_back({L / 2, W + t / 2, L / 2 + t, t / 2, 0, h, 0});
  s.boxes.push_back({-t / 2, W / 2, t / 2, W / 2 + t, 0, h, 0});
  s.boxes.push_back({L + t / 2, W / 2, t / 2, W / 2 + t, 0, h, 0});
}

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

float hit_cylinder(const SceneCylinder& c, const Vec3f& o, const Vec3f& d) {
  const float ox = o.x - c.x_mm, oy = o.y - c.y_mm;
  const float a = d.x * d.x + d.y * d.y;
  float best = kInf;
  if (a > 1e-12f) {
    const float b = 2.0f * (ox * d.x + oy * d.y);
    const float cc = ox * ox + oy * oy - c.radius_mm * c.radius_mm;
    const float disc = b * b - 4.0f * a * cc;
    if (disc >= 0.0f) {
      const float t = (-b - std::sqrt(disc)) / (2.0f * a);
      const float z = o.z + t * d.z;
      if (t > 0.0f && z >= c.z0_mm && z <= c.z1_mm) best = t;
    }
  }
  if (d.z < 0.0f && o.z > c.z1_mm) {  // top cap
    const float t = (c.z1_mm - o.z) / d.z;
    const float x = ox + t * d.x, y = oy + t * d.y;
    if (t > 0.0f && x * x + y * y <= c.radius_mm * c.radius_mm && t < best) best = t;
  }
  return best;
}

float hit_box(const SceneBox& b, const Vec3f& o, const Vec3f& d) {
  const float c = std::cos(-b.yaw_rad), s = std::sin(-b.yaw_rad);
  const float ox = o.x - b.x_mm, oy = o.y - b.y_mm;
  const float lo[3] = {-b.half_x_mm, -b.half_y_mm, b.z0_mm};
  const float hi[3] = {b.half_x_mm, b.half_y_mm, b.z1_mm};
  const float po[3] = {c * ox - s * oy, s * ox + c * oy, o.z};
  const float pd[3] = {c * d.x - s * d.y, s * d.x + c * d.y, d.z};
  float tn = -kInf, tf = kInf;
  for (int k = 0; k < 3; ++k) {
    if (std::fabs(pd[k]) < 1e-12f) {
      if (po[k] < lo[k] || po[k] > hi[k]) return kInf;
      continue;
    }
    float t1 = (lo[k] - po[k]) / pd[k], t2 = (hi[k] - po[k]) / pd[k];
    if (t1 > t2) std::swap(t1, t2);
    tn = std::max(tn, t1);
    tf = std::min(tf, t2);
  }
  if (tn > tf || tn <= 0.0f) return kInf;
  return tn;
}

}  // namespace

namespace {

bool occluded(const Scene& s, const Vec3f& from, const Vec3f& to) {
  const Vec3f d{to.x - from.x, to.y - from.y, to.z - from.z};  // parameter 1 = the point itself
  constexpr float kBefore = 0.995f;                            // ignore the surface the point lies on
  for (const SceneCylinder& c : s.cylinders)
    if (hit_cylinder(c, from, d) < kBefore) return true;
  for (const SceneBox& b : s.boxes)
    if (hit_box(b, from, d) < kBefore) return true;
  return false;
}

// Smooth noise: a coarse grid of Gaussian values, bilinearly interpolated to pixels.
void add_smooth_noise(std::vector<double>& field, int scale, double sigma, std::mt19937& rng) {
  const int gw = kWidth / scale + 2, gh = kHeight / scale + 2;
  std::normal_distribution<double> n(0.0, sigma);
  std::vector<double> g(static_cast<std::size_t>(gw * gh));
  for (double& x : g) x = n(rng);
  for (int v = 0; v < kHeight; ++v) {
    const double fy = static_cast<double>(v) / scale;
    const int y0 = static_cast<int>(fy);
    const double wy = fy - y0;
    for (int u = 0; u < kWidth; ++u) {
      const double fx = static_cast<double>(u) / scale;
      const int x0 = static_cast<int>(fx);
      const double wx = fx - x0;
      auto at = [&](int x, int y) { return g[static_cast<std::size_t>(y * gw + x)]; };
      field[static_cast<std::size_t>(v * kWidth + u)] +=
          (1 - wy) * ((1 - wx) * at(x0, y0) + wx * at(x0 + 1, y0)) +
          wy * ((1 - wx) * at(x0, y0 + 1) + wx * at(x0 + 1, y0 + 1));
    }
  }
}

}  // namespace

namespace {

// The true optical depth of every pixel by ray casting (inf: nothing hit; -1: in the projector's IR shadow)
// and, with ids, the truth index of what each pixel sees.
void trace_depth(const Scene& s, const RobotRays& rays, std::vector<float>& depth, std::vector<int>* ids) {
  const SensorEffects& fx = s.effects;
  const float ch = std::cos(s.pose.heading_rad), sh = std::sin(s.pose.heading_rad);
  auto to_field = [&](const Vec3f& p) {
    return Vec3f{s.pose.x_mm + ch * p.x - sh * p.y, s.pose.y_mm + sh * p.x + ch * p.y, p.z};
  };
  const Vec3f o = to_field(rays.origin());
  const Eigen::Vector3d proj_cam(fx.projector_offset_mm, 0.0, 0.0);
  const Eigen::Vector3d proj_robot = mount_rotation(s.mount) * proj_cam + mount_translation(s.mount);
  const Vec3f projector = to_field({static_cast<float>(proj_robot.x()), static_cast<float>(proj_robot.y()),
                                    static_cast<float>(proj_robot.z())});
  depth.assign(kPixels, kInf);
  if (ids) ids->assign(kPixels, -1);
  for (int i = 0; i < kPixels; ++i) {
    const Vec3f r = rays.ray(i);
    const Vec3f d{ch * r.x - sh * r.y, sh * r.x + ch * r.y, r.z};  // t along d is the optical depth (mm)
    float t = d.z < 0.0f ? -o.z / d.z : kInf;
    int id = -1;
    for (const SceneCylinder& c : s.cylinders) {
      const float h = hit_cylinder(c, o, d);
      if (h < t) t = h, id = c.truth;
    }
    for (const SceneBox& b : s.boxes) {
      const float h = hit_box(b, o, d);
      if (h < t) t = h, id = b.truth;
    }
    if (fx.shadows && t < kInf && occluded(s, projector, {o.x + t * d.x, o.y + t * d.y, o.z + t * d.z})) {
      t = -1.0f;
      id = -1;  // in the projector's shadow the sensor sees nothing
    }
    if (ids) (*ids)[static_cast<std::size_t>(i)] = id;
    depth[static_cast<std::size_t>(i)] = t;
  }
}

// Ragged edges: the farther side of a depth edge drops out or takes the nearer depth.
void ragged_edges(const SensorEffects& fx, std::vector<float>& depth, std::mt19937& rng) {
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const std::vector<float> d0 = depth;
  for (int v = 1; v < kHeight - 1; ++v) {
    for (int u = 1; u < kWidth - 1; ++u) {
      const auto i = static_cast<std::size_t>(v * kWidth + u);
      const float t = d0[i];
      if (!(t > 0.0f && t < kInf)) continue;
      float nearest = t;
      for (const int k : {-1, 1, -kWidth, kWidth}) {
        const float n = d0[static_cast<std::size_t>(static_cast<int>(i) + k)];
        if (n > 0.0f && n < nearest) nearest = n;
      }
      if (nearest >= t * (1.0 - fx.edge_jump)) continue;
      const double x = uni(rng);
      if (x < fx.edge_drop) {
        depth[i] = -1.0f;
      } else if (x < fx.edge_drop + fx.edge_fatten) {
        depth[i] = nearest;
      }
    }
  }
}

// The raw disparity of one pixel at optical depth t (> 0, finite) with noise, the smooth noise field's value
// and the corner distortion; kRawNoReading when it falls outside what the sensor reports.
std::uint16_t raw_of(const Scene& s, int i, float t, double smooth, std::normal_distribution<double>& white,
                     std::mt19937& rng) {
  const SensorEffects& fx = s.effects;
  const int u = i % kWidth, v = i / kWidth;
  double fr = s.device.depth_offset_raw - 10.0 * s.device.depth_scale_cm / t;
  const double sigma = s.noise_sigma_raw + fx.noise_sigma_per_m * t * 1e-3;
  if (sigma > 0.0) fr += sigma * white(rng);
  fr += smooth;
  if (fx.corner_distortion_raw != 0.0) {
    const double du = u - 320.0, dv = v - 240.0;
    fr += fx.corner_distortion_raw * (du * du + dv * dv) / (320.0 * 320.0 + 240.0 * 240.0);
  }
  const double rr = std::round(fr);
  if (t >= 480.0f && rr >= 0.0 && rr < s.device.depth_offset_raw && rr < 2047.0)
    return static_cast<std::uint16_t>(rr);
  return kRawNoReading;
}

}  // namespace

void render_depth(const Scene& s, std::uint16_t* out, std::mt19937& rng, std::vector<int>* ids) {
  const SensorEffects& fx = s.effects;
  const DepthModel model(s.device);
  const RobotRays rays(model, s.mount);
  std::vector<float> depth;
  trace_depth(s, rays, depth, ids);
  if (fx.edge_drop > 0.0 || fx.edge_fatten > 0.0) ragged_edges(fx, depth, rng);
  std::vector<double> smooth(kPixels, 0.0);
  if (fx.correlated_scale_px > 0 && fx.correlated_sigma_raw > 0.0) {
    for (int scale : {fx.correlated_scale_px, 4 * fx.correlated_scale_px, 16 * fx.correlated_scale_px})
      add_smooth_noise(smooth, scale, fx.correlated_sigma_raw, rng);
  }
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> white(0.0, 1.0);
  for (int i = 0; i < kPixels; ++i) {
    const float t = depth[static_cast<std::size_t>(i)];
    const bool seen = t > 0.0f && t < kInf && i % kWidth < kWidth - s.dead_columns;
    out[i] = seen && !(fx.dropout > 0.0 && uni(rng) < fx.dropout)
                 ? raw_of(s, i, t, smooth[static_cast<std::size_t>(i)], white, rng)
                 : kRawNoReading;
  }
}

void compute_visibility(Scene& s, const std::vector<int>& only) {
  Scene clean = s;  // geometry, and the IR shadows if the scene has them (a shadowed part is not seen)
  clean.effects = SensorEffects{};
  clean.effects.shadows = s.effects.shadows;
  clean.effects.projector_offset_mm = s.effects.projector_offset_mm;
  clean.noise_sigma_raw = 0.0;
  std::vector<std::uint16_t> raw(kPixels);
  std::vector<int> ids;
  std::mt19937 rng(1);
  render_depth(clean, raw.data(), rng, &ids);
  std::vector<int> seen(s.truth.size(), 0);
  for (int id : ids)
    if (id >= 0) ++seen[static_cast<std::size_t>(id)];
  clean.effects.shadows = false;  // alone, an element does not shadow what the sensor sees of it
  for (std::size_t k = 0; k < s.truth.size(); ++k) {
    if (!only.empty() && std::find(only.begin(), only.end(), static_cast<int>(k)) == only.end()) continue;
    Scene alone = clean;
    alone.cylinders.clear();
    alone.boxes.clear();
    for (const SceneCylinder& c : clean.cylinders)
      if (c.truth == static_cast<int>(k)) alone.cylinders.push_back(c);
    for (const SceneBox& b : clean.boxes)
      if (b.truth == static_cast<int>(k)) alone.boxes.push_back(b);
    std::vector<int> alone_ids;
    render_depth(alone, raw.data(), rng, &alone_ids);
    const auto total = std::count(alone_ids.begin(), alone_ids.end(), static_cast<int>(k));
    s.truth[k].visible = total > 0 ? static_cast<float>(seen[k]) / static_cast<float>(total) : 0.0f;
  }
}

SensorEffects kinect_v1_effects() {
  SensorEffects e;
  e.shadows = true;
  e.noise_sigma_per_m = 0.25;
  e.correlated_sigma_raw = 0.2;
  e.correlated_scale_px = 8;
  e.dropout = 0.0005;
  e.edge_drop = 0.3;
  e.edge_fatten = 0.3;
  return e;
}

Scene demo_scene(int variant) {
  Scene s;
  s.pose = {1500.0f, 150.0f, static_cast<float>(std::numbers::pi / 2)};
  s.noise_sigma_raw = 0.4;
  add_border_walls(s);
  const float shift = static_cast<float>(variant % 3) * 40.0f;
  add_element(s, ElementClass::kPawn, 1500.0f + shift, 1050.0f);
  add_element(s, ElementClass::kPawn, 1150.0f, 1050.0f - shift);
  add_element(s, ElementClass::kPawn, 1850.0f, 1400.0f);
  add_element(s, ElementClass::kTwoPawns, 1050.0f + shift, 1450.0f);
  add_element(s, ElementClass::kKing, 1300.0f, 1750.0f);
  add_element(s, ElementClass::kKingOnPawn, 1750.0f - shift, 1900.0f);
  add_robot(s, {2150.0f, 1750.0f, 0.3f, 320.0f, 280.0f, 340.0f});
  return s;
}

}  // namespace kp
