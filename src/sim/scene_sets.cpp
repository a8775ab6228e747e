// Scene sets for the bench: the paper's tests (Table 1-3) and harder ones, with the measured sensor model.
#include "kp/scene_sets.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>

#include "kp/field_filter.hpp"
#include "kp/station_set.hpp"
#include "kp/tracking_set.hpp"

namespace kp {

namespace {
constexpr float kDeg = static_cast<float>(std::numbers::pi / 180.0);

const char* const kSets[] = {"paper-pawns", "paper-kings", "paper-stacks",  "far",     "walls",
                             "enemy",       "occlusion",   "moving",        "clutter", "turning",
                             "debris",      "tracking",    "station-robots"};

std::vector<ElementClass> repeat(ElementClass c, int n) {
  return std::vector<ElementClass>(static_cast<std::size_t>(n), c);
}

// Where a random robot may stand: at x, a y in [y0, y1], turned by yaw (mm, rad).
struct RobotSpot {
  float x, y0, y1, yaw;
};

// An enemy robot of the k-th shape (cycling) and a random size (220-350 mm across, body 250-350 mm high) at
// the spot's x and a y where it stands clear of every element already placed (none if 50 tries find no
// room).
void add_random_robot(Scene& sc, const RobotSpot& at, int k, std::mt19937& rng) {
  RobotBody body = random_robot_body(k, rng);
  body.x_mm = at.x;
  body.yaw_rad = at.yaw;
  std::uniform_real_distribution<float> ys(at.y0, at.y1);
  const float reach = robot_reach_mm(body);
  for (int attempt = 0; attempt < 50; ++attempt) {
    body.y_mm = ys(rng);
    bool clear = true;
    for (const TrueObject& t : sc.truth)
      clear = clear && std::hypot(t.x_mm - body.x_mm, t.y_mm - body.y_mm) > reach + 130.0f;
    if (!clear) continue;
    add_robot(sc, body);
    return;
  }
}
}  // namespace

RobotBody random_robot_body(int k, std::mt19937& rng) {
  std::uniform_real_distribution<float> size(220.0f, 350.0f), high(250.0f, 350.0f);
  const auto shape = static_cast<RobotShape>(k % kRobotShapeCount);
  float sx = size(rng);
  const float sy = size(rng), h = high(rng);
  // a cylinder robot is at least 300 mm across: narrower, it would be a king on a pawn to this method
  if (shape == RobotShape::kCylinder) sx = std::max(sx, 300.0f);
  return {0.0f, 0.0f, 0.0f, sx, sy, h, shape};
}

float robot_reach_mm(const RobotBody& b) {
  return b.shape == RobotShape::kCylinder ? b.size_x_mm / 2 : std::hypot(b.size_x_mm, b.size_y_mm) / 2;
}

namespace {

// An element placed so far, seen from the robot: range, bearing, half its angular width, height.
struct Placed {
  float r, b, half, h;
};

// Whether an element at (x, y), range r and bearing b keeps 300 mm from every one placed and, unless hiding
// is allowed, is not behind one that is high or too close in front of it on the same line of sight.
bool room_for(const Scene& s, const std::vector<Placed>& placed, const Placed& at, float x, float y,
              bool allow_hidden) {
  for (const Placed& p : placed) {
    const float dx = x - (s.pose.x_mm + p.r * std::cos(p.b)), dy = y - (s.pose.y_mm + p.r * std::sin(p.b));
    if (std::hypot(dx, dy) < 300.0f) return false;
    if (allow_hidden || std::fabs(at.b - p.b) >= at.half + p.half) continue;
    // same line of sight: the nearer one must be low and far enough
    const Placed& nearer = p.r < at.r ? p : at;
    const float ratio = std::max(at.r, p.r) / std::min(at.r, p.r);
    if (nearer.h > 100.0f || ratio < 1.6f) return false;
  }
  return true;
}

}  // namespace

Scene place_elements(const std::vector<ElementClass>& classes, unsigned seed, float min_range,
                     float max_range, bool allow_hidden, bool vary_figures) {
  Scene s;
  s.pose = {150.0f, 1050.0f, 0.0f};
  s.noise_sigma_raw = 0.9;  // the real sensor's sd on a clean plane (kinect-v1.md: 0.93 raw units)
  add_border_walls(s);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> range(min_range, max_range), bearing(-24.0f * kDeg, 24.0f * kDeg);
  std::vector<Placed> placed;
  std::mt19937 figure_rng(seed ^ 0x9e3779b9u);  // its own stream: the placement stays the same
  std::uniform_int_distribution<int> figure(0, kFigureCount - 1);
  std::uniform_real_distribution<float> figure_yaw(0.0f, 3.14159f);
  for (ElementClass c : classes) {
    for (int attempt = 0; attempt < 1000; ++attempt) {
      const float r = range(rng), b = bearing(rng);
      const float x = s.pose.x_mm + r * std::cos(b), y = s.pose.y_mm + r * std::sin(b);
      if (x < 250 || x > 2850 || y < 250 || y > 1850) continue;
      const float half = std::atan(130.0f / r);
      const float h = c == ElementClass::kPawn ? 50.0f : (c == ElementClass::kTwoPawns ? 100.0f : 300.0f);
      if (!room_for(s, placed, {r, b, half, h}, x, y, allow_hidden)) continue;
      const Figure f = vary_figures ? static_cast<Figure>(figure(figure_rng)) : Figure::kColumn;
      add_element(s, c, x, y, f, vary_figures ? figure_yaw(figure_rng) : 0.0f);
      placed.push_back({r, b, half, h});
      break;
    }
  }
  return s;
}

std::vector<std::string> scene_set_names() {
  return {std::begin(kSets), std::end(kSets)};
}

bool parse_effect_levels(const std::string& text, EffectLevels& out, std::string& error) {
  EffectLevels l;
  if (text == "off") {
    out = {0.0, 0.0, 0.0, 0.0, 0.0};
    return true;
  }
  std::size_t at = 0;
  while (at < text.size()) {
    const std::size_t end = std::min(text.find(',', at), text.size());
    const std::string item = text.substr(at, end - at);
    const std::size_t eq = item.find('=');
    double* target = nullptr;
    const std::string key = item.substr(0, eq);
    if (key == "noise") target = &l.noise;
    if (key == "device") target = &l.device;
    if (key == "mount") target = &l.mount;
    if (key == "jitter") target = &l.jitter;
    if (key == "pose") target = &l.pose;
    char* stop = nullptr;
    const std::string value = eq == std::string::npos ? std::string() : item.substr(eq + 1);
    const double v = std::strtod(value.c_str(), &stop);
    if (!target || value.empty() || *stop != '\0' || !(v >= 0.0 && v <= 10.0)) {
      error = fmt::format(
          "bad effect level '{}': expected NAME=LEVEL with NAME one of noise, device, mount, jitter, pose "
          "and "
          "LEVEL in [0, 10], or 'off'",
          item);
      return false;
    }
    *target = v;
    at = end + 1;
  }
  out = l;
  return true;
}

namespace {

// The random streams a set draws from, in the order its constellations draw: one generator and the normal
// distributions of the mount and pose errors (they carry state from one draw to the next).
struct SetRandom {
  std::mt19937 rng;
  std::normal_distribution<float> mount_err{0.0f, 0.25f}, height_err{0.0f, 3.0f}, pos_err{0.0f, 15.0f},
      heading_err{0.0f, 0.5f * kDeg};
};

// Elements 100-250 mm from the far and side walls, all in view.
Scene walls_scene(int k, std::mt19937& rng) {
  Scene sc;
  sc.pose = {200.0f, 1050.0f, 0.0f};
  sc.noise_sigma_raw = 0.9;
  add_border_walls(sc);
  std::uniform_real_distribution<float> gap(100.0f, 250.0f), along(700.0f, 1400.0f), x(2300.0f, 2600.0f);
  add_element(sc, ElementClass::kPawn, 3000.0f - gap(rng), along(rng));
  add_element(sc, ElementClass::kKing, x(rng), 2100.0f - gap(rng), static_cast<Figure>(k % kFigureCount),
              0.3f * static_cast<float>(k));
  add_element(sc, ElementClass::kPawn, x(rng), gap(rng));
  add_element(sc, ElementClass::kTwoPawns, 2750.0f, 1650.0f);
  return sc;
}

// People, bags and boxes just outside the border walls, in view.
Scene clutter_scene(unsigned s, std::mt19937& rng) {
  auto c = repeat(ElementClass::kPawn, 6);
  c.push_back(ElementClass::kKing);
  Scene sc = place_elements(c, s, 600.0f, 2600.0f, false, true);
  std::uniform_real_distribution<float> along(1400.0f, 2900.0f), gap(60.0f, 500.0f), size(80.0f, 250.0f),
      high(60.0f, 450.0f), yaw(0.0f, 3.14159f), far_y(300.0f, 1800.0f);
  for (int j = 0; j < 6; ++j) {
    // beyond the side walls (y < 0, y > 2100) or the far wall (x > 3000), clear of the wall by 60-500 mm
    const bool person = j < 3;
    const float hx = size(rng), hy = size(rng);
    const float reach = person ? 230.0f : std::hypot(hx, hy);  // centre to the farthest point (mm)
    const int side = j % 3;
    const float clear = 22.0f + gap(rng) + reach;
    const float x = side == 2 ? 3000.0f + clear : along(rng);
    const float y = side == 0 ? -clear : side == 1 ? 2100.0f + clear : far_y(rng);
    if (person) {  // two legs and a body
      sc.cylinders.push_back({x, y - 110.0f, 60.0f, 0.0f, 850.0f});
      sc.cylinders.push_back({x, y + 110.0f, 60.0f, 0.0f, 850.0f});
      sc.boxes.push_back({x, y, 120.0f, 200.0f, 850.0f, 1500.0f, 0.0f});
    } else {  // a bag, a box, a chair
      sc.boxes.push_back({x, y, hx, hy, 0.0f, high(rng), yaw(rng)});
    }
  }
  return sc;
}

// Debris: what a team finds on a real field that is no game element. Each kind is one truth object (class
// robot: reported, if at all, as an obstacle) made of boxes and vertical cylinders.
struct DebrisPart {
  bool box;
  float dx, dy, half_x, half_y_or_radius, z1;  // offset from the object's centre, size, top (mm)
};

void add_debris(Scene& sc, Debris kind, float x, float y, float yaw, const std::vector<DebrisPart>& parts) {
  const int id = static_cast<int>(sc.truth.size());
  const float c = std::cos(yaw), sn = std::sin(yaw);
  float reach = 0.0f, top = 0.0f;
  for (const DebrisPart& p : parts) {
    const float px = x + c * p.dx - sn * p.dy, py = y + sn * p.dx + c * p.dy;
    if (p.box) {
      sc.boxes.push_back({px, py, p.half_x, p.half_y_or_radius, 0.0f, p.z1, yaw, id});
      reach = std::max(reach, std::hypot(p.dx, p.dy) + std::hypot(p.half_x, p.half_y_or_radius));
    } else {
      sc.cylinders.push_back({px, py, p.half_y_or_radius, 0.0f, p.z1, id});
      reach = std::max(reach, std::hypot(p.dx, p.dy) + p.half_y_or_radius);
    }
    top = std::max(top, p.z1);
  }
  TrueObject t{ElementClass::kRobot, x, y, top};
  t.debris = kind;
  t.reach_mm = reach;
  sc.truth.push_back(t);
}

// The parts of one piece of debris of the given kind, drawn from rng.
std::vector<DebrisPart> debris_parts(Debris kind, std::mt19937& rng) {
  using U = std::uniform_real_distribution<float>;
  if (kind == Debris::kBox) {  // 100-400 mm across, 40-200 mm high
    U side(50.0f, 200.0f), high(40.0f, 200.0f);
    return {{true, 0.0f, 0.0f, side(rng), side(rng), high(rng)}};
  }
  if (kind == Debris::kBag) {  // three to five overlapping lumps, 30-120 mm high
    U off(-90.0f, 90.0f), size(40.0f, 110.0f), high(30.0f, 120.0f);
    std::vector<DebrisPart> parts;
    const int n = 3 + static_cast<int>(rng() % 3);
    parts.reserve(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k)  // (a braced list: drawn left to right)
      parts.push_back({k % 2 == 0, off(rng), off(rng), size(rng), size(rng), high(rng)});
    return parts;
  }
  // a figure on its side: a body 200-260 mm long, 60-130 mm thick, and a wider head or foot at one end
  U length(100.0f, 130.0f), thick(30.0f, 65.0f), head(50.0f, 70.0f);
  const float l = length(rng), t = thick(rng), h = head(rng);
  return {{true, 0.0f, 0.0f, l, t, 2.0f * t}, {true, l - 0.5f * h, 0.0f, 0.5f * h, h, 2.0f * h}};
}

// Where debris of the given reach fits in view, clear of every truth object by gap_mm; nullopt if nowhere.
std::optional<std::pair<float, float>> debris_spot(const Scene& sc, float reach, float gap_mm,
                                                   std::mt19937& rng) {
  std::uniform_real_distribution<float> range(800.0f, 2600.0f), bearing(-22.0f * kDeg, 22.0f * kDeg);
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const float r = range(rng), b = bearing(rng);
    const float x = sc.pose.x_mm + r * std::cos(b), y = sc.pose.y_mm + r * std::sin(b);
    if (x < 200 + reach || x > 2900 - reach || y < 200 + reach || y > 1900 - reach) continue;
    bool clear = true;
    for (const TrueObject& t : sc.truth) {
      const float other = t.debris == Debris::kNone ? 100.0f : t.reach_mm;
      clear = clear && std::hypot(x - t.x_mm, y - t.y_mm) > reach + other + gap_mm;
    }
    if (clear) return std::make_pair(x, y);
  }
  return std::nullopt;
}

// The debris set: five game elements, two boxes, a bag and a lying figure clear of them, and a pawn touching
// the first box on the side facing the robot.
Scene debris_scene(unsigned s) {
  using C = ElementClass;
  Scene sc = place_elements({C::kPawn, C::kPawn, C::kTwoPawns, C::kKing, C::kKingOnPawn}, s, 700.0f, 2500.0f,
                            false, true);
  std::mt19937 drng(s * 7919u + 17u);
  std::uniform_real_distribution<float> yaw(0.0f, 3.14159f);
  for (const Debris kind : {Debris::kBox, Debris::kBox, Debris::kBag, Debris::kFigure}) {
    const std::vector<DebrisPart> parts = debris_parts(kind, drng);
    float reach = 0.0f;
    for (const DebrisPart& p : parts)
      reach = std::max(reach, std::hypot(p.dx, p.dy) + std::hypot(p.half_x, p.half_y_or_radius));
    if (const auto at = debris_spot(sc, reach, kind == Debris::kBox ? 260.0f : 60.0f, drng))
      add_debris(sc, kind, at->first, at->second, yaw(drng), parts);
  }
  for (const TrueObject& t : sc.truth) {  // a pawn against the first box, between it and the robot
    if (t.debris != Debris::kBox) continue;
    const SceneBox& b = *std::find_if(sc.boxes.begin(), sc.boxes.end(), [&](const SceneBox& x) {
      return x.truth == static_cast<int>(&t - sc.truth.data());
    });
    const float dx = sc.pose.x_mm - t.x_mm, dy = sc.pose.y_mm - t.y_mm, n = std::hypot(dx, dy);
    // distance from the box's centre to its side along (dx, dy), in the box's own axes
    const float lx = std::fabs((dx * std::cos(b.yaw_rad) + dy * std::sin(b.yaw_rad)) / n);
    const float ly = std::fabs((-dx * std::sin(b.yaw_rad) + dy * std::cos(b.yaw_rad)) / n);
    const float side = std::min(lx > 1e-6f ? b.half_x_mm / lx : 1e9f, ly > 1e-6f ? b.half_y_mm / ly : 1e9f);
    const float d = side + 102.0f;
    add_element(sc, C::kPawn, t.x_mm + d * dx / n, t.y_mm + d * dy / n);
    break;
  }
  return sc;
}

// The k-th constellation of a named set (seed s for the placement); none for an unknown name.
std::optional<Scene> set_scene(const std::string& name, unsigned s, int k, std::mt19937& rng) {
  using C = ElementClass;
  if (name == "paper-pawns") return place_elements(repeat(C::kPawn, 10), s, 600.0f, 3000.0f, false, true);
  if (name == "paper-kings") {
    auto c = repeat(C::kPawn, 8);
    c.insert(c.end(), {C::kKing, C::kKing});
    return place_elements(c, s, 600.0f, 3000.0f, false, true);
  }
  if (name == "paper-stacks")
    return place_elements({C::kKing, C::kKing, C::kKingOnPawn, C::kKingOnTwoPawns}, s, 600.0f, 3000.0f, false,
                          true);
  if (name == "far") return place_elements(repeat(C::kPawn, 8), s, 2500.0f, 3500.0f, false, true);
  if (name == "walls") return walls_scene(k, rng);
  if (name == "enemy") {
    auto c = repeat(C::kPawn, 5);
    c.push_back(C::kKing);
    Scene sc = place_elements(c, s, 600.0f, 2200.0f, false, true);
    std::uniform_real_distribution<float> yaw(0.0f, 3.14159f);
    add_random_robot(sc, {2500.0f, 500.0f, 1600.0f, yaw(rng)}, k, rng);
    return sc;
  }
  if (name == "occlusion") {  // kings and stacks in front of pawns: some partly or wholly hidden
    Scene sc = place_elements(
        {C::kKing, C::kKingOnPawn, C::kPawn, C::kPawn, C::kPawn, C::kTwoPawns, C::kPawn, C::kPawn}, s, 700.0f,
        2600.0f, true, true);
    add_random_robot(sc, {1700.0f, 600.0f, 1500.0f, 0.5f}, k + 1, rng);
    return sc;
  }
  if (name == "clutter") return clutter_scene(s, rng);
  if (name == "debris") return debris_scene(s);
  if (name == "tracking") {  // the robots and their paths come with the frames (add_tracking_frames)
    Scene sc;
    sc.pose = {150.0f, 1050.0f, 0.0f};
    add_border_walls(sc);
    return sc;
  }
  if (name == "station-robots") return station_robots_scene(k, rng);
  if (name == "moving" || name == "turning") {
    auto c = repeat(C::kPawn, 6);
    c.push_back(C::kKing);
    return place_elements(c, s, 900.0f, 2800.0f, false, true);
  }
  return std::nullopt;
}

// The measured sensor model with its noise and edge effects scaled by the noise level.
void apply_noise(Scene& sc, const EffectLevels& L) {
  if (L.noise > 0.0) {
    sc.effects = kinect_v1_effects();
    sc.effects.noise_sigma_per_m *= L.noise;
    sc.effects.correlated_sigma_raw *= L.noise;
    sc.effects.dropout = std::min(1.0, sc.effects.dropout * L.noise);
    sc.effects.edge_drop = std::min(0.5, sc.effects.edge_drop * L.noise);
    sc.effects.edge_fatten = std::min(0.5, sc.effects.edge_fatten * L.noise);
  } else {
    sc.effects = SensorEffects{};
  }
  sc.noise_sigma_raw = kKinectV1SigmaRaw * L.noise;
}

// Per-device calibration error (the true constants are not the nominal ones the firmware is given), and the
// real mount's difference from the configured one.
void apply_device_and_mount(Scene& sc, const EffectLevels& L, SetRandom& r) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0), corner(0.0, 3.0);
  const double d_offset = 1.5 * unit(r.rng), d_scale = 0.01 * unit(r.rng), d_focal = 0.005 * unit(r.rng),
               d_cx = 4.0 * unit(r.rng), d_cy = 4.0 * unit(r.rng), d_corner = corner(r.rng);
  sc.device.depth_offset_raw += L.device * d_offset;
  sc.device.depth_scale_cm *= 1.0 + L.device * d_scale;
  sc.device.focal_px *= 1.0 + L.device * d_focal;
  sc.device.cx_px += L.device * d_cx;
  sc.device.cy_px += L.device * d_cy;
  sc.effects.corner_distortion_raw = L.device * d_corner;
  sc.mount.pitch_deg += L.mount * r.mount_err(r.rng);
  sc.mount.roll_deg += L.mount * r.mount_err(r.rng);
  sc.mount.height_mm += L.mount * r.height_err(r.rng);
}

// Driving at 0.3 m/s with a 3 Hz pitch bounce; odometry drifts.
void add_moving_frames(SimScene& sim, const EffectLevels& L, std::mt19937& rng) {
  const Scene& sc = sim.scene;
  const double pitch0 = sc.mount.pitch_deg;
  std::normal_distribution<float> jitter(0.0f, 0.1f), drift(0.0f, 1.0f);
  Pose2D odo = sim.reported_pose;
  for (int f = 0; f < 90; ++f) {
    FrameState st;
    st.true_pose = sc.pose;
    st.true_pose.x_mm += 10.0f * static_cast<float>(f);
    // 1 % odometry scale error
    odo.x_mm =
        sim.reported_pose.x_mm + 10.0f * static_cast<float>(f) * (1.0f + 0.01f * static_cast<float>(L.pose));
    odo.y_mm += static_cast<float>(L.pose) * drift(rng);
    st.reported_pose = odo;
    const double phase = 2.0 * std::numbers::pi * 3.0 * f / 30.0;
    st.pitch_deg = pitch0 + L.jitter * (0.6 * std::sin(phase) + jitter(rng));
    st.bounce_g = L.jitter * 0.05 * std::sin(phase);
    sim.frames.push_back(st);
  }
}

// Driving at 0.5 m/s and turning at 90 deg/s (an arc of 318 mm radius), poses exact (the pose error off), for
// 30 frames: what the capture-time compensation is for (docs/robot.md). The frames' exposures are at f / 30 s
// and they arrive one modelled exposure-to-arrival time later.
void add_turning_frames(SimScene& sim) {
  sim.arc = Arc{sim.scene.pose, 500.0, std::numbers::pi / 2.0};
  sim.arrival_lag_s = 0.0333;
  sim.reported_pose = sim.scene.pose;
  for (int f = 0; f < 30; ++f) {
    FrameState st;
    st.true_pose = sim.arc->at(f / 30.0);
    st.reported_pose = st.true_pose;
    st.pitch_deg = sim.scene.mount.pitch_deg;
    sim.frames.push_back(st);
  }
}

}  // namespace

Pose2D Arc::at(double t_s) const {
  const double h0 = start.heading_rad, h = h0 + turn_rad_s * t_s;
  Pose2D p = start;
  if (std::fabs(turn_rad_s) < 1e-9) {
    p.x_mm += static_cast<float>(speed_mm_s * t_s * std::cos(h0));
    p.y_mm += static_cast<float>(speed_mm_s * t_s * std::sin(h0));
  } else {  // the integral of the speed along the heading h0 + w t
    const double r = speed_mm_s / turn_rad_s;
    p.x_mm += static_cast<float>(r * (std::sin(h) - std::sin(h0)));
    p.y_mm += static_cast<float>(-r * (std::cos(h) - std::cos(h0)));
  }
  p.heading_rad = static_cast<float>(h);
  return p;
}

bool make_scene_set(const std::string& name, unsigned seed, int constellations, std::vector<SimScene>& out,
                    const EffectLevels& levels) {
  out.clear();
  SetRandom r{std::mt19937(seed * 7919u + 17u)};
  const EffectLevels& L = levels;
  for (int k = 0; k < constellations; ++k) {
    std::optional<Scene> scene = set_scene(name, seed * 1000u + static_cast<unsigned>(k), k, r.rng);
    if (!scene) return false;
    Scene& sc = *scene;
    apply_noise(sc, L);
    apply_device_and_mount(sc, L, r);
    compute_visibility(sc);  // as this sensor sees it: true mount, true constants, IR shadows
    SimScene sim{sc, sc.pose, {}, 8.0, std::nullopt, 0.0};
    sim.reported_pose.x_mm += static_cast<float>(L.pose) * r.pos_err(r.rng);  // odometry-like pose error
    sim.reported_pose.y_mm += static_cast<float>(L.pose) * r.pos_err(r.rng);
    sim.reported_pose.heading_rad += static_cast<float>(L.pose) * r.heading_err(r.rng);
    sim.accel_noise_counts = 8.0 * L.jitter;
    if (name == "moving") add_moving_frames(sim, L, r.rng);
    if (name == "turning") add_turning_frames(sim);
    if (name == "tracking") add_tracking_frames(sim, k % 2 == 0 ? 2 : 1, L, r.rng);
    if (name == "station-robots") add_station_frames(sim, 2 + k % 3, r.rng);
    out.push_back(sim);
  }
  return true;
}

SimScene calibration_scene(const SimScene& like, unsigned seed) {
  Scene sc;
  sc.pose = {150.0f, 1050.0f, 0.0f};
  sc.mount = like.scene.mount;
  sc.device = like.scene.device;
  sc.effects = like.scene.effects;
  sc.noise_sigma_raw = like.scene.noise_sigma_raw;
  sc.dead_columns = like.scene.dead_columns;
  add_border_walls(sc);
  // rows ahead of the robot, bearings staggered from row to row so that no pawn hides another's socket
  const float rows[] = {650.0f, 1050.0f, 1500.0f, 1950.0f, 2400.0f, 2650.0f};
  for (int i = 0; i < 6; ++i) {
    for (const float b : {i % 2 ? -5.0f : -15.0f, i % 2 ? 15.0f : 5.0f})
      add_element(sc, ElementClass::kPawn, sc.pose.x_mm + rows[i] * std::cos(b * kDeg),
                  sc.pose.y_mm + rows[i] * std::sin(b * kDeg));
  }
  // (placed so that none hides another: visible is left at 1, which saves 13 renders)
  std::mt19937 rng(seed * 31u + 7u);
  std::normal_distribution<float> pos(0.0f, 2.0f), heading(0.0f, 0.15f * kDeg);
  SimScene sim{sc, sc.pose, {}, 8.0, std::nullopt, 0.0};
  sim.reported_pose.x_mm += pos(rng);
  sim.reported_pose.y_mm += pos(rng);
  sim.reported_pose.heading_rad += heading(rng);
  return sim;
}

namespace {

// v with the given decimals: exactly the number its text at that precision reads back as (the file stays
// short and reads back as it always did).
double decimals(double v, int digits) {
  return std::strtod(fmt::format("{:.{}f}", v, digits).c_str(), nullptr);
}

toml::table pose_table(const Pose2D& p) {
  return toml::table{{"x_mm", decimals(p.x_mm, 1)},
                     {"y_mm", decimals(p.y_mm, 1)},
                     {"heading_deg", decimals(p.heading_rad / kDeg, 3)}};
}

toml::table mount_table(const MountConfig& m) {
  return toml::table{{"pitch_deg", decimals(m.pitch_deg, 3)},
                     {"roll_deg", decimals(m.roll_deg, 3)},
                     {"height_mm", decimals(m.height_mm, 1)}};
}

toml::table device_table(const DeviceConstants& d) {
  return toml::table{{"depth_scale_cm", decimals(d.depth_scale_cm, 2)},
                     {"depth_offset_raw", decimals(d.depth_offset_raw, 3)},
                     {"focal_px", decimals(d.focal_px, 3)},
                     {"cx_px", decimals(d.cx_px, 3)},
                     {"cy_px", decimals(d.cy_px, 3)}};
}

// The [[object]] tables: each true object in the field frame and in the robot frame of the true pose.
toml::array object_tables(const Scene& sc) {
  toml::array objects;
  const PoseTransform tf(sc.pose);
  for (const TrueObject& o : sc.truth) {
    float rx, ry;
    tf.to_robot(o.x_mm, o.y_mm, rx, ry);
    toml::table t{{"class", std::string(class_name(o.cls))},
                  {"x_mm", decimals(o.x_mm, 1)},
                  {"y_mm", decimals(o.y_mm, 1)},
                  {"robot_x_mm", decimals(rx, 1)},
                  {"robot_y_mm", decimals(ry, 1)},
                  {"height_mm", decimals(o.height_mm, 1)},
                  {"visible", decimals(o.visible, 3)}};
    if (o.debris != Debris::kNone) {
      t.insert("debris", std::string(debris_name(o.debris)));
      t.insert("reach_mm", decimals(o.reach_mm, 1));
    }
    objects.push_back(std::move(t));
  }
  return objects;
}

// The [[frame]] tables of a moving robot.
toml::array frame_tables(const std::vector<FrameState>& frames) {
  toml::array out;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const FrameState& st = frames[f];
    out.push_back(toml::table{{"index", static_cast<std::int64_t>(f)},
                              {"true_x_mm", decimals(st.true_pose.x_mm, 1)},
                              {"true_y_mm", decimals(st.true_pose.y_mm, 1)},
                              {"true_heading_deg", decimals(st.true_pose.heading_rad / kDeg, 3)},
                              {"reported_x_mm", decimals(st.reported_pose.x_mm, 1)},
                              {"reported_y_mm", decimals(st.reported_pose.y_mm, 1)},
                              {"reported_heading_deg", decimals(st.reported_pose.heading_rad / kDeg, 3)},
                              {"pitch_deg", decimals(st.pitch_deg, 3)}});
    if (st.objects.empty()) continue;
    toml::array moving;
    for (const MovingTruth& m : st.objects)
      moving.push_back(toml::table{{"index", m.index},
                                   {"x_mm", decimals(m.x_mm, 1)},
                                   {"y_mm", decimals(m.y_mm, 1)},
                                   {"heading_deg", decimals(m.yaw_rad / kDeg, 3)},
                                   {"vx_mm_s", decimals(m.vx_mm_s, 1)},
                                   {"vy_mm_s", decimals(m.vy_mm_s, 1)},
                                   {"visible", decimals(m.visible, 3)}});
    out.back().as_table()->insert("object", std::move(moving));
  }
  return out;
}

}  // namespace

std::string truth_toml(const SimScene& s, const std::string& set_name) {
  const Scene& sc = s.scene;
  toml::table device = device_table(sc.device);
  device.insert("corner_distortion_raw", decimals(sc.effects.corner_distortion_raw, 3));
  toml::table t{{"set", set_name},
                {"true_pose", pose_table(sc.pose)},
                {"reported_pose", pose_table(s.reported_pose)},
                {"nominal_mount", mount_table(MountConfig{})},
                {"true_mount", mount_table(sc.mount)},
                {"nominal_device", device_table(DeviceConstants{})},
                {"device", std::move(device)},
                {"object", object_tables(sc)}};
  if (!s.frames.empty()) t.insert("frame", frame_tables(s.frames));
  std::ostringstream out;
  out << "# Ground truth of one simulated constellation (kp-dev simulate): the true and reported poses, the\n"
         "# configured (nominal) and the true mount and device constants, and every object on the field.\n"
      << toml::toml_formatter{t, toml::format_flags::relaxed_float_precision} << '\n';
  return out.str();
}

}  // namespace kp
