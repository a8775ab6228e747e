// Ray casting of floor, cylinders and boxes with the paper's depth model inverted: raw = offset - 10 scale /
// D.
#include "kp/scene_render.hpp"

#include <cmath>
#include <limits>
#include <numbers>

namespace kp {

void add_element(Scene& s, ElementClass c, float x, float y) {
  float base = 0.0f;
  int pawns_below = 0;
  switch (c) {
    case ElementClass::kPawn:
      s.cylinders.push_back({x, y, 100.0f, 0.0f, 50.0f});
      s.truth.push_back({c, x, y, 50.0f});
      return;
    case ElementClass::kTwoPawns:
      s.cylinders.push_back({x, y, 100.0f, 0.0f, 100.0f});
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
  base = 50.0f * static_cast<float>(pawns_below);
  s.cylinders.push_back({x, y, 100.0f, 0.0f, base + 50.0f});           // pawns below + the king's own base
  s.cylinders.push_back({x, y, 40.0f, base + 50.0f, base + 200.0f});   // figure
  s.cylinders.push_back({x, y, 60.0f, base + 200.0f, base + 250.0f});  // head
  s.truth.push_back({c, x, y, base + 250.0f});
}

void add_robot(Scene& s, float x, float y, float yaw, float sx, float sy, float h) {
  s.boxes.push_back({x, y, sx / 2, sy / 2, 0.0f, h, yaw});
  s.cylinders.push_back({x, y, 40.0f, h, h + 80.0f});
  s.truth.push_back({ElementClass::kRobot, x, y, h + 80.0f});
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

void render_depth(const Scene& s, std::uint16_t* out, std::mt19937& rng) {
  const DepthModel model(s.device);
  const RobotRays rays(model, s.mount);
  const float ch = std::cos(s.pose.heading_rad), sh = std::sin(s.pose.heading_rad);
  const Vec3f ro = rays.origin();
  const Vec3f o{s.pose.x_mm + ch * ro.x - sh * ro.y, s.pose.y_mm + sh * ro.x + ch * ro.y, ro.z};
  std::normal_distribution<double> noise(0.0, s.noise_sigma_raw > 0 ? s.noise_sigma_raw : 1.0);
  const double scale10 = 10.0 * s.device.depth_scale_cm;
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const int i = v * kWidth + u;
      const Vec3f& r = rays.ray(i);
      const Vec3f d{ch * r.x - sh * r.y, sh * r.x + ch * r.y, r.z};  // t along d is the optical depth (mm)
      float t = d.z < 0.0f ? -o.z / d.z : kInf;
      for (const SceneCylinder& c : s.cylinders) t = std::min(t, hit_cylinder(c, o, d));
      for (const SceneBox& b : s.boxes) t = std::min(t, hit_box(b, o, d));
      std::uint16_t raw = kRawNoReading;
      if (t < kInf && u < kWidth - s.dead_columns) {
        double fr = s.device.depth_offset_raw - scale10 / t;
        if (s.noise_sigma_raw > 0) fr += noise(rng);
        const double rr = std::round(fr);
        if (t >= 480.0f && rr >= 0.0 && rr < s.device.depth_offset_raw && rr < 2047.0)
          raw = static_cast<std::uint16_t>(rr);
      }
      out[i] = raw;
    }
  }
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
  add_robot(s, 2150.0f, 1750.0f, 0.3f, 320.0f, 280.0f, 340.0f);
  return s;
}

}  // namespace kp
