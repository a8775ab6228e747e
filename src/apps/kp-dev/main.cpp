// kp-dev, the developer tool: simulate scene sets into fakenect dumps and bench the firmware on them.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "kinect_perception_can.h"
#include "kp/bench.hpp"
#include "kp/can_encoder.hpp"
#include "kp/can_log.hpp"
#include "kp/dump_writer.hpp"
#include "kp/line_output.hpp"
#include "kp/log.hpp"
#include "kp/scene_render.hpp"
#include "kp/scene_sets.hpp"
#include "kp/station_scene.hpp"
#include "kp/tracking_set.hpp"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitDump = 1;  // unwritable dump
constexpr int kExitArgs = 2;  // bad arguments

struct SimulateArgs {
  std::string scene_set = "demo";
  unsigned seed = 1;
  std::string out;
  int frames = 10;
  int constellations = 5;
  std::string effects;  ///< effect levels (scene sets only)
};

// The motion controller's POSE messages of a robot on an arc, every 10 ms from 0.2 s before the first
// exposure to 0.2 s after the last, as candump -L would log them off the bus (0.2 ms after they are due).
bool write_pose_log(const std::string& path, const kp::Arc& arc, int frames) {
  kp::LineFile out;
  std::string err;
  if (!out.open(path, err)) {
    spdlog::error("{}", err);
    return false;
  }
  kp::CanLogWriter log(out, "can0");
  for (int k = -20; k <= frames * 10 / 3 + 20; ++k) {
    const double t = 0.01 * k;
    const kp::Pose2D p = arc.at(t);
    const double h = std::remainder(static_cast<double>(p.heading_rad), 2.0 * 3.14159265358979);
    const kp_can_pose m{kp::can_i16(p.x_mm), kp::can_i16(p.y_mm), kp::can_i16(h * 1e4),
                        static_cast<std::uint16_t>((k + 20) * 10)};
    kp_can_frame f;
    kp_can_encode_pose(&m, KP_CAN_DEFAULT_BASE_ID, &f);
    if (!log.write(f, 1700000000.0 + t + 0.0002)) break;
  }
  if (!out.close(err)) {
    spdlog::error("{}", err);
    return false;
  }
  return true;
}

// One constellation's dump (depth and accelerometer files) and its truth.toml in dir; false after a message.
bool write_constellation(const std::string& dir, kp::SimScene& sim, int max_frames,
                         const std::string& set_name, std::mt19937& rng, std::vector<std::uint16_t>& raw) {
  std::string err;
  kp::DumpWriter w;
  if (!w.open(dir, err)) {
    spdlog::error("{}", err);
    return false;
  }
  const int frames =
      sim.frames.empty() ? max_frames : std::min<int>(max_frames, static_cast<int>(sim.frames.size()));
  sim.frames.resize(sim.frames.empty() ? 0 : static_cast<std::size_t>(frames));
  std::normal_distribution<double> accel_noise(0.0, 1.0);  // x sim.accel_noise_counts (819 per g)
  for (int f = 0; f < frames; ++f) {
    // a moving, bouncing robot: this frame's pose and pitch, and where the moving objects are
    const kp::Scene sc = kp::scene_at_frame(sim, static_cast<std::size_t>(f));
    const double bounce_g = sim.frames.empty() ? 0.0 : sim.frames[static_cast<std::size_t>(f)].bounce_g;
    kp::render_depth(sc, raw.data(), rng);
    const double host = 1700000000.0 + f / 30.0 + sim.arrival_lag_s;  // (the recorder stamps the arrival)
    const auto ts = 2000000u * static_cast<unsigned>(f + 1);
    // gravity seen by the pitched and rolled sensor (kp::attitude_from_accel's axes), plus the bounce's own
    // acceleration and noise
    const double p = sc.mount.pitch_deg * 3.14159265 / 180.0, rl = sc.mount.roll_deg * 3.14159265 / 180.0;
    const double g = 819.0 * (1.0 + bounce_g);
    auto counts = [&](double v) {
      return static_cast<std::int16_t>(std::lround(v + sim.accel_noise_counts * accel_noise(rng)));
    };
    kp::AccelSample acc;
    acc.accel_x = counts(g * std::sin(rl) * std::cos(p));
    acc.accel_y = counts(-g * std::cos(rl) * std::cos(p));
    acc.accel_z = counts(g * std::sin(p));
    if (!w.write_depth(raw.data(), host, ts, err) || !w.write_accel(acc, host + 0.001, ts, err)) {
      spdlog::error("{}", err);
      return false;
    }
  }
  if (sim.arc && !write_pose_log(dir + "/poses.can", *sim.arc, frames)) return false;
  std::FILE* t = std::fopen((dir + "/truth.toml").c_str(), "w");
  const std::string truth = kp::truth_toml(sim, set_name);
  const bool ok = w.close(err) && t && std::fputs(truth.c_str(), t) >= 0;
  if ((t && std::fclose(t) != 0) || !ok) {
    spdlog::error("cannot write {}", dir);
    return false;
  }
  return true;
}

// A station's landmarks.toml (the square corners it sees, each pixel off by up to perturb_px as a person
// picking them gives) and station-truth.toml (its true pose) in dir; false if they cannot be written.
bool write_station_files(const std::string& dir, const kp::Scene& scene, double perturb_px,
                         std::mt19937& rng) {
  std::uniform_real_distribution<double> off(-perturb_px, perturb_px);
  std::string marks = fmt::format(
      "# The landmarks of a simulated station: the field's square corners in view, at their pixels (off by "
      "up "
      "to {} px).\n",
      perturb_px);
  for (const kp::SimLandmark& l : kp::station_landmarks(scene)) {
    const double du = perturb_px > 0 ? off(rng) : 0.0, dv = perturb_px > 0 ? off(rng) : 0.0;
    marks += fmt::format(
        "[[landmark]]\nu_px = {:.2f}\nv_px = {:.2f}\nx_mm = {:.1f}\ny_mm = {:.1f}\nz_mm = {:.1f}\n",
        l.u_px + du, l.v_px + dv, l.x_mm, l.y_mm, l.z_mm);
  }
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  kp::scene_camera_to_field(scene, r, t);
  const std::string truth = fmt::format(
      "# The simulated station's true pose (field frame): the camera's optical centre and its mount\n"
      "x_mm = {:.1f}\ny_mm = {:.1f}\nheight_mm = {:.1f}\npitch_deg = {:.2f}\nroll_deg = {:.2f}\n"
      "yaw_deg = {:.2f}\n",
      t.x(), t.y(), t.z(), scene.mount.pitch_deg, scene.mount.roll_deg,
      std::remainder(scene.pose.heading_rad * 180.0 / std::numbers::pi, 360.0));
  std::ofstream lf(dir + "/landmarks.toml"), tf(dir + "/station-truth.toml");
  lf << marks;
  tf << truth;
  return static_cast<bool>(lf.flush()) && static_cast<bool>(tf.flush());
}

// A named bench set: OUT/c0, OUT/c1, ... each a dump of the constellation plus its truth.toml, and in
// OUT/cK/calibration the same sensor on pawns at known spots.
int simulate_set(const SimulateArgs& a) {
  std::vector<kp::SimScene> scenes;
  kp::EffectLevels levels;
  std::string level_error;
  if (!a.effects.empty() && !kp::parse_effect_levels(a.effects, levels, level_error)) {
    spdlog::error("--effects: {}", level_error);
    return kExitArgs;
  }
  if (!kp::make_scene_set(a.scene_set, a.seed, a.constellations, scenes, levels)) {
    std::string names = "demo, station";
    for (const std::string& n : kp::scene_set_names()) names += ", " + n;
    spdlog::error("unknown scene set '{}' (available: {})", a.scene_set, names);
    return kExitArgs;
  }
  std::error_code ec;
  std::filesystem::create_directories(a.out, ec);
  std::mt19937 rng(a.seed);
  std::vector<std::uint16_t> raw(kp::kPixels);
  for (std::size_t k = 0; k < scenes.size(); ++k) {
    kp::SimScene& sim = scenes[k];
    const std::string dir = fmt::format("{}/c{}", a.out, k);
    if (!write_constellation(dir, sim, a.frames, a.scene_set, rng, raw)) return kExitDump;
    if (a.scene_set == "station-robots") {  // its landmarks and true pose instead of a robot's calibration
      std::mt19937 mark_rng(a.seed * 137u + static_cast<unsigned>(k));
      if (!write_station_files(dir, sim.scene, 2.0, mark_rng)) return kExitDump;
      continue;
    }
    // the same sensor seen on pawns at known spots: what a team records to calibrate its Kinect
    std::mt19937 calib_rng(a.seed * 131u + static_cast<unsigned>(k));
    kp::SimScene calib = kp::calibration_scene(sim, a.seed * 100u + static_cast<unsigned>(k));
    if (!write_constellation(dir + "/calibration", calib, std::min(a.frames, 5), "calibration", calib_rng,
                             raw))
      return kExitDump;
  }
  spdlog::info("wrote {} constellations x {} frames of scene set '{}' (seed {}) to {}", scenes.size(),
               a.frames, a.scene_set, a.seed, a.out);
  return kExitOk;
}

// The station: a Kinect on a tripod outside a field corner (kp::station_scene), its frames, and its
// landmarks at their exact pixels and its true pose, for station calibrate.
int simulate_station(const SimulateArgs& a) {
  kp::DumpWriter w;
  std::string err;
  if (!w.open(a.out, err)) {
    spdlog::error("{}", err);
    return kExitArgs;
  }
  std::mt19937 rng(a.seed);
  const kp::Scene scene = kp::station_scene();
  std::vector<std::uint16_t> raw(kp::kPixels);
  for (int k = 0; k < a.frames; ++k) {
    kp::render_depth(scene, raw.data(), rng);
    if (!w.write_depth(raw.data(), 1700000000.0 + k / 30.0, 2000000u * static_cast<unsigned>(k + 1), err)) {
      spdlog::error("{}", err);
      return kExitDump;
    }
  }
  if (!w.close(err) || !write_station_files(a.out, scene, 0.0, rng)) {
    spdlog::error("cannot write {}: {}", a.out, err);
    return kExitDump;
  }
  spdlog::info("wrote {} frames of the station to {}", a.frames, a.out);
  return kExitOk;
}

int run_simulate(const SimulateArgs& a) {
  if (a.scene_set == "station") return simulate_station(a);
  if (a.scene_set != "demo") return simulate_set(a);
  kp::DumpWriter w;
  std::string err;
  if (!w.open(a.out, err)) {
    spdlog::error("{}", err);
    return kExitArgs;
  }
  std::mt19937 rng(a.seed);
  const kp::Scene scene = kp::demo_scene(static_cast<int>(a.seed));
  std::vector<std::uint16_t> raw(kp::kPixels);
  for (int k = 0; k < a.frames; ++k) {
    kp::render_depth(scene, raw.data(), rng);
    const auto ts = static_cast<std::uint32_t>(2000000u * static_cast<unsigned>(k + 1));
    const double host = 1700000000.0 + k / 30.0;
    kp::AccelSample acc;  // level sensor pitched down: gravity along the sensor's -y and z
    acc.accel_y = static_cast<std::int16_t>(-819.0 * std::cos(scene.mount.pitch_deg * 3.14159265 / 180.0));
    acc.accel_z = static_cast<std::int16_t>(819.0 * std::sin(scene.mount.pitch_deg * 3.14159265 / 180.0));
    if (!w.write_depth(raw.data(), host, ts, err) || !w.write_accel(acc, host + 0.001, ts, err)) {
      spdlog::error("{}", err);
      return kExitDump;
    }
  }
  if (!w.close(err)) {
    spdlog::error("{}", err);
    return kExitDump;
  }
  nlohmann::ordered_json truth = {{"pose",
                                   {{"x_mm", scene.pose.x_mm},
                                    {"y_mm", scene.pose.y_mm},
                                    {"heading_deg", scene.pose.heading_rad * 180.0 / std::numbers::pi}}},
                                  {"objects", nlohmann::ordered_json::array()}};
  for (const kp::TrueObject& o : scene.truth)
    truth["objects"].push_back(
        {{"class", kp::class_name(o.cls)}, {"x_mm", o.x_mm}, {"y_mm", o.y_mm}, {"height_mm", o.height_mm}});
  std::ofstream f(a.out + "/truth.json");
  f << truth.dump() << '\n';
  if (!f.flush()) {
    spdlog::error("cannot write {}/truth.json", a.out);
    return kExitDump;
  }
  spdlog::info("wrote {} frames of scene set '{}' (seed {}) to {}", a.frames, a.scene_set, a.seed, a.out);
  return kExitOk;
}

}  // namespace

namespace {

int run_main(int argc, char** argv) {
  CLI::App app{"kp-dev: scene simulator and bench of the kinect-perception firmware"};
  app.require_subcommand(1);

  SimulateArgs sa;
  CLI::App* simulate = app.add_subcommand("simulate", "Render a synthetic scene set into a fakenect dump");
  simulate->add_option(
      "--scene-set", sa.scene_set,
      "scene set: demo, station, paper-pawns, paper-kings, paper-stacks, far, walls, enemy, occlusion, "
      "debris, moving, clutter, turning, tracking, station-robots");
  simulate->add_option("--seed", sa.seed, "random seed");
  simulate->add_option("--frames", sa.frames, "frames to render")->check(CLI::Range(1, 10000));
  simulate->add_option("--effects", sa.effects,
                       "effect levels of a bench set, e.g. noise=1,device=0,mount=2,jitter=1,pose=1 "
                       "(1 = expected, 0 = off; 'off' = all 0)");
  simulate->add_option("--constellations", sa.constellations, "constellations of a bench set")
      ->check(CLI::Range(1, 1000));
  simulate->add_option("--out", sa.out, "output directory")->required();

  kp::BenchOptions bo;
  CLI::App* bench =
      app.add_subcommand("bench", "Replay simulated constellations and score them like the paper");
  bench->add_option("DIR", bo.dirs, "constellation directories (with truth.toml), or their parents")
      ->required();
  bench->add_option("--config", bo.config, "TOML configuration file");
  bench->add_option("--json", bo.json, "also write the results as JSON");
  bench->add_flag("--calibrate", bo.calibrate,
                  "first calibrate each constellation's sensor from its calibration/ dump (as a team would)");
  bench->add_flag("--misses", bo.misses,
                  "print every miss, confusion and false detection (robot frame of the true pose, mm)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitArgs;
  }
  kp::LogOptions log;
  log.program = "kp-dev";
  kp::init_logging(log);
  if (*bench) return kp::run_bench(bo);
  if (*simulate) return run_simulate(sa);
  return kExitArgs;
}

}  // namespace

int main(int argc, char** argv) {
  return kp::run_guarded("kp-dev", run_main, argc, argv);
}
