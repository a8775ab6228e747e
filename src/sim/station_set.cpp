// The station bench set: the station's placement, the people beside the field, the robots' paths.
#include "kp/station_set.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "kp/field_filter.hpp"
#include "kp/scene_render.hpp"
#include "kp/station_scene.hpp"
#include "kp/tracking_set.hpp"

namespace kp {

namespace {

constexpr double kStationFrameS = 1.0 / 30.0;
constexpr int kStationFrames = 90;  // 3 s
constexpr float kFieldLengthMm = 3000.0f, kFieldWidthMm = 2100.0f;
constexpr float kMaxCameraRangeMm = 3700.0f;  // the device's max depth (4 m), less a robot's reach
constexpr float kDegToRad = static_cast<float>(std::numbers::pi / 180.0);

// A person: two legs, a torso and a head (1.6-1.85 m), facing yaw; one truth object (debris "person").
void add_person(Scene& sc, float x, float y, float yaw, float height) {
  const int id = static_cast<int>(sc.truth.size());
  const float c = std::cos(yaw), s = std::sin(yaw), hip = 0.48f * height, neck = 0.83f * height;
  for (const float side : {-100.0f, 100.0f})
    sc.cylinders.push_back({x - s * side, y + c * side, 65.0f, 0.0f, hip, id});
  sc.boxes.push_back({x, y, 120.0f, 210.0f, hip, neck, yaw, id});
  sc.cylinders.push_back({x, y, 95.0f, neck, height, id});
  TrueObject t{ElementClass::kRobot, x, y, height};
  t.debris = Debris::kPerson;
  t.reach_mm = 220.0f;
  sc.truth.push_back(t);
}

// Whether a field point is in the camera's horizontal view (26 of its 28.5 degrees) within range (mm).
bool in_view(const Scene& sc, float x, float y, float min_mm, float max_mm) {
  float rx = 0.0f, ry = 0.0f;
  PoseTransform(sc.pose).to_robot(x, y, rx, ry);
  const float r = std::hypot(rx, ry);
  return r >= min_mm && r <= max_mm && std::fabs(std::atan2(ry, rx)) < 26.0f * kDegToRad;
}

// Two or three people outside the border, in view, apart; a referee inside it in every third constellation.
void add_people(Scene& sc, int k, std::mt19937& rng) {
  std::uniform_real_distribution<float> along(0.0f, 1.0f), out(150.0f, 700.0f), tall(1600.0f, 1850.0f),
      yaw(-3.14159f, 3.14159f), in(100.0f, 300.0f);
  const int people = 2 + static_cast<int>(rng() % 2) + (k % 3 == 0 ? 1 : 0);
  for (int p = 0, attempt = 0; p < people && attempt < 2000; ++attempt) {
    const bool referee = k % 3 == 0 && p == 0;
    const int side = static_cast<int>(rng() % 4);
    const float off = referee ? -in(rng) : out(rng), a = along(rng);
    const float x = side < 2 ? a * kFieldLengthMm : (side == 2 ? -off : kFieldLengthMm + off);
    const float y = side < 2 ? (side == 0 ? -off : kFieldWidthMm + off) : a * kFieldWidthMm;
    bool clear = in_view(sc, x, y, 1200.0f, 4200.0f);
    for (const TrueObject& t : sc.truth)
      clear = clear && (t.debris != Debris::kPerson || std::hypot(t.x_mm - x, t.y_mm - y) > 600.0f);
    if (!clear) continue;
    add_person(sc, x, y, yaw(rng), tall(rng));
    ++p;
  }
}

// An enemy with its body and sampled path.
struct Mover {
  RobotBody body;
  float reach_mm = 0.0f;
  std::vector<PathSample> samples;
};

// Whether a path stays on the field, within the camera's range, clear of the people and the other robots.
bool station_path_fits(const Scene& sc, const Mover& m, const std::vector<Mover>& others) {
  Eigen::Vector3d cam(sc.pose.x_mm, sc.pose.y_mm, sc.mount.height_mm);
  for (std::size_t f = 0; f < m.samples.size(); ++f) {
    const Pose2D& p = m.samples[f].pose;
    if (p.x_mm < m.reach_mm + 30.0f || p.x_mm > kFieldLengthMm - m.reach_mm - 30.0f ||
        p.y_mm < m.reach_mm + 30.0f || p.y_mm > kFieldWidthMm - m.reach_mm - 30.0f)
      return false;
    if ((Eigen::Vector3d(p.x_mm, p.y_mm, 0.0) - cam).norm() > kMaxCameraRangeMm) return false;
    for (const TrueObject& t : sc.truth)
      if (t.debris == Debris::kPerson && std::hypot(p.x_mm - t.x_mm, p.y_mm - t.y_mm) < m.reach_mm + 300.0f)
        return false;
    for (const Mover& o : others)
      if (std::hypot(p.x_mm - o.samples[f].pose.x_mm, p.y_mm - o.samples[f].pose.y_mm) <
          m.reach_mm + o.reach_mm + 60.0f)
        return false;
  }
  return true;
}

// The bearing interval a truth object covers from the camera (rad).
std::pair<double, double> bearing_interval(const Scene& sc, float x, float y, float reach) {
  float rx = 0.0f, ry = 0.0f;
  PoseTransform(sc.pose).to_robot(x, y, rx, ry);
  const double b = std::atan2(ry, rx), half = std::atan(reach / std::hypot(rx, ry));
  return {b - half, b + half};
}

// Where a field point projects in the image (px), and whether it is in front of the camera.
bool project(const Scene& sc, const Eigen::Vector3d& p, double& u, double& v) {
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  scene_camera_to_field(sc, r, t);
  const Eigen::Vector3d c = r.transpose() * (p - t);
  const double depth = -c.z();
  if (depth <= 1.0) return false;
  u = sc.device.cx_px + sc.device.focal_px * c.x() / depth;
  v = sc.device.cy_px - sc.device.focal_px * c.y() / depth;
  return true;
}

// Frame f's visible share of each robot: 0 when its middle is not in the image (20 px inside its edges),
// 1 when nothing nearer is within 4 degrees of it in bearing, else rendered (what is seen of it over what is
// seen of it alone: occluded by a person, a robot, or in a projector's shadow).
void set_visibility(SimScene& sim, std::size_t f) {
  std::vector<MovingTruth>& objs = sim.frames[f].objects;
  Scene sc = scene_at_frame(sim, f);
  bool render = false;
  for (MovingTruth& m : objs) {
    const TrueObject& t = sc.truth[static_cast<std::size_t>(m.index)];
    double u = 0.0, v = 0.0;
    const bool in =
        project(sc, {m.x_mm, m.y_mm, 0.5 * t.height_mm}, u, v) && u > 20 && u < 620 && v > 20 && v < 460;
    m.visible = in ? 1.0f : 0.0f;
    if (!in) continue;
    const auto a = bearing_interval(sc, m.x_mm, m.y_mm, 250.0f);
    for (std::size_t k = 0; k < sc.truth.size(); ++k) {
      const TrueObject& o = sc.truth[k];
      const bool nearer = std::hypot(o.x_mm - sc.pose.x_mm, o.y_mm - sc.pose.y_mm) <
                          std::hypot(m.x_mm - sc.pose.x_mm, m.y_mm - sc.pose.y_mm) + 200.0f;
      if (static_cast<int>(k) == m.index || !nearer ||
          (o.debris != Debris::kPerson && o.cls != ElementClass::kRobot))
        continue;
      const auto b = bearing_interval(sc, o.x_mm, o.y_mm, o.debris == Debris::kPerson ? o.reach_mm : 250.0f);
      render = render || (a.first < b.second + 0.07 && b.first < a.second + 0.07);
    }
  }
  if (!render) return;
  std::vector<int> robots;
  for (const MovingTruth& m : objs)
    if (m.visible > 0.0f) robots.push_back(m.index);
  compute_visibility(sc, robots);
  for (MovingTruth& m : objs)
    if (m.visible > 0.0f) m.visible = sc.truth[static_cast<std::size_t>(m.index)].visible;
}

}  // namespace

Scene station_robots_scene(int k, std::mt19937& rng) {
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f), high(1000.0f, 2500.0f), outside(200.0f, 600.0f);
  Scene sc;
  const int where = static_cast<int>(rng() % 8);  // 0-3: a corner, 4-7: the middle of a side
  const float cx = kFieldLengthMm / 2, cy = kFieldWidthMm / 2, off = outside(rng);
  float x = 0.0f, y = 0.0f;
  if (where < 4) {
    x = (where == 1 || where == 2) ? kFieldLengthMm : 0.0f;
    y = where >= 2 ? kFieldWidthMm : 0.0f;
    const float d = std::hypot(x - cx, y - cy);
    x += off * (x - cx) / d;
    y += off * (y - cy) / d;
  } else {
    const int side = where - 4;
    x = side % 2 == 0 ? cx + 300.0f * unit(rng) : (side == 1 ? kFieldLengthMm + off : -off);
    y = side % 2 == 1 ? cy + 300.0f * unit(rng) : (side == 0 ? -off : kFieldWidthMm + off);
  }
  sc.pose = {x, y, std::atan2(cy - y, cx - x) + 5.0f * kDegToRad * unit(rng)};
  sc.mount = MountConfig{};
  sc.mount.height_mm = high(rng);
  sc.mount.pitch_deg =
      std::atan2(sc.mount.height_mm, std::hypot(cx - x, cy - y)) * 180.0 / std::numbers::pi + 3.0 * unit(rng);
  sc.mount.roll_deg = unit(rng);
  add_border_walls(sc);
  add_people(sc, k, rng);
  return sc;
}

void add_station_frames(SimScene& sim, int robots, std::mt19937& rng) {
  std::uniform_real_distribution<float> ux(300.0f, kFieldLengthMm - 300.0f),
      uy(300.0f, kFieldWidthMm - 300.0f), uyaw(-3.14159f, 3.14159f);
  std::vector<Mover> movers;
  for (int round = 0; round < 20 && movers.size() < static_cast<std::size_t>(robots); ++round) {
    movers.clear();
    for (int k = 0; k < robots; ++k) {
      Mover m{random_robot_body(static_cast<int>(rng() % kRobotShapeCount), rng), 0.0f, {}};
      m.reach_mm = robot_reach_mm(m.body);
      for (int attempt = 0; attempt < 1000; ++attempt) {
        m.samples =
            sample_path(random_path({ux(rng), uy(rng), uyaw(rng)}, kStationFrames * kStationFrameS, rng),
                        kStationFrames, kStationFrameS);
        if (!station_path_fits(sim.scene, m, movers)) continue;
        movers.push_back(m);
        break;
      }
    }
  }
  const int first = static_cast<int>(sim.scene.truth.size());
  for (Mover& m : movers) {
    m.body.x_mm = m.samples[0].pose.x_mm;
    m.body.y_mm = m.samples[0].pose.y_mm;
    m.body.yaw_rad = m.samples[0].pose.heading_rad;
    add_robot(sim.scene, m.body);
  }
  for (int f = 0; f < kStationFrames; ++f) {
    FrameState st{sim.scene.pose, sim.reported_pose, sim.scene.mount.pitch_deg, 0.0, {}};
    for (std::size_t k = 0; k < movers.size(); ++k) {
      const PathSample& s = movers[k].samples[static_cast<std::size_t>(f)];
      st.objects.push_back({first + static_cast<int>(k), s.pose.x_mm, s.pose.y_mm, s.pose.heading_rad,
                            s.vx_mm_s, s.vy_mm_s, 1.0f});
    }
    sim.frames.push_back(st);
    set_visibility(sim, static_cast<std::size_t>(f));
  }
}

}  // namespace kp
