// The fixed frames of the speed benchmark and the reference-equivalence test: simulated scenes and real
// dumps.
#include "speed_frames.hpp"

#include <random>
#include <stdexcept>

#include "kp/dump_reader.hpp"
#include "kp/scene_render.hpp"
#include "kp/scene_sets.hpp"

namespace kp {

namespace {

SpeedFrame simulated(const std::string& name, const SimScene& s, unsigned seed) {
  SpeedFrame f;
  f.name = name;
  f.raw.resize(kPixels);
  std::mt19937 rng(seed);
  render_depth(s.scene, f.raw.data(), rng);
  f.pose = s.reported_pose;  // the nominal mount and device: Config{} (the scene's true ones differ)
  return f;
}

SpeedFrame real(const std::string& name, const std::string& dir, const std::string& config) {
  SpeedFrame f;
  f.name = name;
  std::string err;
  if (!load_config_file(config, f.cfg, err)) throw std::runtime_error(err);
  DumpReader r;
  if (!r.open(dir, err)) throw std::runtime_error(err);
  f.raw.resize(kPixels);
  if (r.entries().empty() || !DumpReader::read_depth(r.entries()[0], f.raw.data(), err))
    throw std::runtime_error(dir + ": " + (err.empty() ? "no depth frame" : err));
  return f;
}

}  // namespace

std::vector<std::string> speed_frame_names() {
  return {"sim-paper-pawns", "sim-paper-stacks", "sim-enemy",          "sim-occlusion",
          "sim-demo",        "real-bugarena",    "real-goodies-block1"};
}

std::vector<SpeedFrame> speed_frames(const std::string& real_dir, const std::string& config_dir,
                                     const std::string& only) {
  std::vector<SpeedFrame> out;
  const auto wanted = [&](const std::string& n) {
    return only.empty() || ("," + only + ",").find("," + n + ",") != std::string::npos;
  };
  for (const char* set : {"paper-pawns", "paper-stacks", "enemy", "occlusion"}) {
    if (!wanted(std::string("sim-") + set)) continue;
    std::vector<SimScene> scenes;
    make_scene_set(set, 1, 1, scenes);
    out.push_back(simulated(std::string("sim-") + set, scenes.at(0), 1));
  }
  if (wanted("sim-demo")) {
    SimScene demo;
    demo.scene = demo_scene(0);
    demo.scene.effects = kinect_v1_effects();
    demo.scene.noise_sigma_raw = kKinectV1SigmaRaw;
    demo.reported_pose = demo.scene.pose;
    out.push_back(simulated("sim-demo", demo, 2));
  }
  if (wanted("real-bugarena"))
    out.push_back(
        real("real-bugarena", real_dir + "/bugarena-2012-03-02_14-36-48", config_dir + "/bugarena.toml"));
  if (wanted("real-goodies-block1"))
    out.push_back(
        real("real-goodies-block1", real_dir + "/goodies-block1", config_dir + "/goodies-block1.toml"));
  return out;
}

}  // namespace kp
