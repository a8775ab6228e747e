// The tracking bench set: random enemy paths kept in view, our robot on an arc, per-frame truth.
#include "kp/tracking_set.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "kp/field_filter.hpp"
#include "kp/scene_render.hpp"

namespace kp {

namespace {

constexpr double kFrameS = 1.0 / 30.0;
constexpr int kFrames = 90;                                       // 3 s
constexpr double kHalfViewRad = 26.0 * std::numbers::pi / 180.0;  // inside the Kinect's 28.5 degrees
constexpr double kMinRangeMm = 800.0, kMaxRangeMm = 3300.0;
constexpr float kFieldX = 3000.0f, kFieldY = 2100.0f;
constexpr int kMaxCloseFrames = 15;  // frames two enemies may be close in view (0.5 s)

// An enemy with its body and its sampled path.
struct Enemy {
  RobotBody body;
  float reach_mm = 0.0f;
  std::vector<PathSample> samples;
};

// The bearing interval an enemy covers from the sensor in frame f (rad).
std::pair<double, double> bearing_span(const Enemy& e, const FrameState& st, std::size_t f) {
  float rx = 0.0f, ry = 0.0f;
  PoseTransform(st.true_pose).to_robot(e.samples[f].pose.x_mm, e.samples[f].pose.y_mm, rx, ry);
  const double b = std::atan2(ry, rx), half = std::atan(e.reach_mm / std::hypot(rx, ry));
  return {b - half, b + half};
}

// Whether two enemies are within 4 degrees of each other as the sensor sees them in frame f (one may hide
// the other, or lie in its projector's shadow).
bool close_in_view(const Enemy& a, const Enemy& b, const FrameState& st, std::size_t f) {
  const auto sa = bearing_span(a, st, f), sb = bearing_span(b, st, f);
  return sa.first < sb.second + 0.07 && sb.first < sa.second + 0.07;
}

// Whether an enemy stays on the field, in view of the sensor and clear of the others in every frame, and
// close in view to another in at most kMaxCloseFrames (a crossing, not one hidden behind the other).
bool path_fits(const Enemy& e, const std::vector<Enemy>& others, const std::vector<FrameState>& frames) {
  int close = 0;
  for (std::size_t f = 0; f < e.samples.size(); ++f) {
    const Pose2D& p = e.samples[f].pose;
    if (p.x_mm < e.reach_mm + 30.0f || p.x_mm > kFieldX - e.reach_mm - 30.0f || p.y_mm < e.reach_mm + 30.0f ||
        p.y_mm > kFieldY - e.reach_mm - 30.0f)
      return false;
    float rx = 0.0f, ry = 0.0f;
    PoseTransform(frames[f].true_pose).to_robot(p.x_mm, p.y_mm, rx, ry);
    const double range = std::hypot(rx, ry);
    if (range < kMinRangeMm || range > kMaxRangeMm) return false;
    if (std::fabs(std::atan2(ry, rx)) + std::atan(e.reach_mm / range) > kHalfViewRad) return false;
    for (const Enemy& o : others)
      if (std::hypot(p.x_mm - o.samples[f].pose.x_mm, p.y_mm - o.samples[f].pose.y_mm) <
          e.reach_mm + o.reach_mm + 60.0f)
        return false;
    for (const Enemy& o : others) close += close_in_view(e, o, frames[f], f) ? 1 : 0;
  }
  return close <= kMaxCloseFrames;
}

// Our robot on an arc at 200 mm/s; odometry 1 % long and drifting 1 mm per frame sideways, the mount
// bouncing at 3 Hz (0.6 degree), as in the moving set, scaled by the effect levels.
void add_own_motion(SimScene& sim, const EffectLevels& L, std::mt19937& rng) {
  std::uniform_real_distribution<double> turn(-0.12, 0.12);
  std::normal_distribution<float> jitter(0.0f, 0.1f), drift(0.0f, 1.0f);
  const Arc arc{sim.scene.pose, 200.0, turn(rng)};
  const Pose2D start = sim.scene.pose;
  float drift_mm = 0.0f;
  for (int f = 0; f < kFrames; ++f) {
    FrameState st;
    st.true_pose = arc.at(f * kFrameS);
    // the reported pose: the true path from the reported start, 1 % too long, plus sideways drift
    const float scale = 1.0f + 0.01f * static_cast<float>(L.pose);
    const float dx = (st.true_pose.x_mm - start.x_mm) * scale, dy = (st.true_pose.y_mm - start.y_mm) * scale;
    drift_mm += static_cast<float>(L.pose) * drift(rng);
    const float h0 = sim.reported_pose.heading_rad - start.heading_rad;
    st.reported_pose = {sim.reported_pose.x_mm + std::cos(h0) * dx - std::sin(h0) * dy,
                        sim.reported_pose.y_mm + std::sin(h0) * dx + std::cos(h0) * dy + drift_mm,
                        st.true_pose.heading_rad + h0};
    const double phase = 2.0 * std::numbers::pi * 3.0 * f * kFrameS;
    st.pitch_deg = sim.scene.mount.pitch_deg + L.jitter * (0.6 * std::sin(phase) + jitter(rng));
    st.bounce_g = L.jitter * 0.05 * std::sin(phase);
    sim.frames.push_back(st);
  }
}

// Each frame's moving objects, and their visible share where two are close in bearing (4 degrees: the
// projector's shadow too).
void add_frame_truth(SimScene& sim, const std::vector<Enemy>& enemies, int first_index) {
  for (std::size_t f = 0; f < sim.frames.size(); ++f) {
    FrameState& st = sim.frames[f];
    for (std::size_t k = 0; k < enemies.size(); ++k) {
      const PathSample& s = enemies[k].samples[f];
      st.objects.push_back({first_index + static_cast<int>(k), s.pose.x_mm, s.pose.y_mm, s.pose.heading_rad,
                            s.vx_mm_s, s.vy_mm_s, 1.0f});
    }
    bool close = false;
    for (std::size_t a = 0; a < enemies.size(); ++a)
      for (std::size_t b = a + 1; b < enemies.size(); ++b)
        close = close || close_in_view(enemies[a], enemies[b], st, f);
    if (!close) continue;
    Scene sc = scene_at_frame(sim, f);
    compute_visibility(sc);
    for (MovingTruth& m : st.objects) m.visible = sc.truth[static_cast<std::size_t>(m.index)].visible;
  }
}

}  // namespace

std::vector<PathSample> sample_path(const EnemyPath& path, int frames, double frame_s) {
  std::vector<PathSample> out;
  constexpr double kStep = 0.001;
  double x = path.start.x_mm, y = path.start.y_mm, h = path.start.heading_rad, v = 0.0, t = 0.0;
  std::size_t seg = 0;
  for (int f = 0; f < frames; ++f) {
    const double until = f * frame_s;
    while (t + 0.5 * kStep < until) {  // a step: speed towards the segment's, then turn and drive
      while (seg < path.segments.size() && t >= path.segments[seg].end_s) ++seg;
      const bool on = seg < path.segments.size();
      const double target = on ? path.segments[seg].speed_mm_s : 0.0;
      const double dv = std::clamp(target - v, -path.accel_mm_s2 * kStep, path.accel_mm_s2 * kStep);
      const double v_mid = v + 0.5 * dv;
      h += (on ? path.segments[seg].turn_rad_s : 0.0) * kStep;
      x += v_mid * std::cos(h) * kStep;
      y += v_mid * std::sin(h) * kStep;
      v += dv;
      t += kStep;
    }
    out.push_back({{static_cast<float>(x), static_cast<float>(y), static_cast<float>(h)},
                   static_cast<float>(v * std::cos(h)),
                   static_cast<float>(v * std::sin(h))});
  }
  return out;
}

EnemyPath random_path(const Pose2D& start, double duration_s, std::mt19937& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto in = [&](double lo, double hi) { return lo + (hi - lo) * unit(rng); };
  EnemyPath p{start, in(1500.0, 3000.0), {}};
  double t = in(0.4, 1.0);
  p.segments.push_back({t, 0.0, 0.0});
  bool stopped = true;
  while (t < duration_s) {
    const double kind = unit(rng);
    if (!stopped && kind < 0.2) {  // a stop, sometimes turning in place
      t += in(0.3, 0.6);
      p.segments.push_back({t, 0.0, unit(rng) < 0.5 ? in(-1.5, 1.5) : 0.0});
      stopped = true;
      continue;
    }
    const double speed = in(300.0, 1000.0);
    const double max_turn = speed / 250.0;  // radius at least 250 mm
    const double turn = kind < 0.6 ? 0.0 : in(-1.0, 1.0) * std::min(2.0, max_turn);
    t += in(0.5, 1.2);
    p.segments.push_back({t, speed, turn});
    stopped = false;
  }
  return p;
}

Scene scene_at_frame(const SimScene& sim, std::size_t f) {
  Scene sc = sim.scene;
  if (f >= sim.frames.size()) return sc;
  const FrameState& st = sim.frames[f];
  sc.pose = st.true_pose;
  sc.mount.pitch_deg = st.pitch_deg;
  const FrameState& first = sim.frames.front();
  for (std::size_t k = 0; k < st.objects.size(); ++k) {
    const MovingTruth& m = st.objects[k];
    const MovingTruth& m0 = first.objects[k];
    move_object(sc, m.index, m.x_mm - m0.x_mm, m.y_mm - m0.y_mm, m.yaw_rad - m0.yaw_rad);
    sc.truth[static_cast<std::size_t>(m.index)].visible = m.visible;
  }
  return sc;
}

void add_tracking_frames(SimScene& sim, int robots, const EffectLevels& levels, std::mt19937& rng) {
  add_own_motion(sim, levels, rng);
  std::uniform_real_distribution<float> ux(1300.0f, 2700.0f), uy(350.0f, 1750.0f), uyaw(-3.14159f, 3.14159f);
  std::vector<Enemy> enemies;
  // one after the other, each on a path that fits beside the ones before; all again if one finds none
  for (int round = 0; round < 20 && enemies.size() < static_cast<std::size_t>(robots); ++round) {
    enemies.clear();
    for (int k = 0; k < robots; ++k) {
      Enemy e{random_robot_body(static_cast<int>(rng() % kRobotShapeCount), rng), 0.0f, {}};
      e.reach_mm = robot_reach_mm(e.body);
      for (int attempt = 0; attempt < 1000; ++attempt) {
        const Pose2D start{ux(rng), uy(rng), uyaw(rng)};
        e.samples = sample_path(random_path(start, kFrames * kFrameS, rng), kFrames, kFrameS);
        if (!path_fits(e, enemies, sim.frames)) continue;
        enemies.push_back(e);
        break;
      }
    }
  }
  const int first_index = static_cast<int>(sim.scene.truth.size());
  for (Enemy& e : enemies) {
    e.body.x_mm = e.samples[0].pose.x_mm;
    e.body.y_mm = e.samples[0].pose.y_mm;
    e.body.yaw_rad = e.samples[0].pose.heading_rad;
    add_robot(sim.scene, e.body);
  }
  add_frame_truth(sim, enemies, first_index);
}

}  // namespace kp
