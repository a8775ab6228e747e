// Calibration run: replay a dump of known elements, match detections to them, fit the device constants.
#include "kp/calibrate_dump.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <sstream>

#include "kp/dump_reader.hpp"
#include "kp/field_filter.hpp"
#include "kp/pipeline.hpp"

namespace kp {

namespace {

// Every element detection of a frame matched to the nearest known element within match_mm (robot frame).
void match_detections(const FrameResult& r, const std::vector<TrueObject>& in_robot, float match_mm,
                      std::vector<CalibrationSample>& samples) {
  for (const Detection& d : r.view()) {
    if (d.cls == ElementClass::kRobot) continue;
    int best = -1;
    float best_d = match_mm;
    for (std::size_t k = 0; k < in_robot.size(); ++k) {
      const float dist = std::hypot(d.robot_x_mm - in_robot[k].x_mm, d.robot_y_mm - in_robot[k].y_mm);
      if (dist < best_d) best_d = dist, best = static_cast<int>(k);
    }
    if (best < 0) continue;
    const TrueObject& t = in_robot[static_cast<std::size_t>(best)];
    samples.push_back({d.robot_x_mm, d.robot_y_mm, t.x_mm, t.y_mm});
  }
}

// What one pass saw: the matched samples and the depth frames replayed.
struct PassResult {
  std::vector<CalibrationSample> samples;
  int frames = 0;
};

// One pass: every depth frame replayed with cfg, its detections matched; false if a frame cannot be read.
bool replay_pass(const DumpReader& dump, const KnownScene& scene, const std::vector<TrueObject>& in_robot,
                 const Config& cfg, PassResult& pass, std::string& error) {
  Pipeline pipeline(cfg);
  std::vector<std::uint16_t> raw(kPixels);
  std::vector<CalibrationSample>& samples = pass.samples;
  int& frames = pass.frames;
  samples.clear();
  frames = 0;
  for (const DumpEntry& e : dump.entries()) {
    if (e.kind != DumpEntry::Kind::kDepth) continue;
    if (!DumpReader::read_depth(e, raw.data(), error)) return false;
    ++frames;
    match_detections(pipeline.process(raw.data(), e.device_timestamp, scene.pose), in_robot, scene.match_mm,
                     samples);
  }
  return true;
}

}  // namespace

bool calibrate_from_dump(const KnownScene& scene, const Config& cfg, DumpCalibration& out,
                         std::string& error) {
  out = {};
  DumpReader dump;
  if (!dump.open(scene.dump_dir, error)) return false;
  const PoseTransform tf(scene.pose);
  std::vector<TrueObject> in_robot = scene.known;
  for (TrueObject& t : in_robot) tf.to_robot(t.x_mm, t.y_mm, t.x_mm, t.y_mm);
  for (const TrueObject& t : in_robot) out.known += t.x_mm > 0.0f ? 1 : 0;
  // Each pass replays with the constants of the one before: the floor fit, the slice heights and the circle
  // fits move with the constants, so a second and third pass take up what the straight lines leave.
  Config pass_cfg = cfg;
  PassResult seen;
  for (int pass = 0; pass < scene.passes; ++pass) {
    if (!replay_pass(dump, scene, in_robot, pass_cfg, seen, error)) return false;
    out.frames = seen.frames;
    out.matched = static_cast<int>(seen.samples.size());
    const DeviceCalibration fit =
        calibrate_device(pass_cfg.device, pass_cfg.mount, seen.samples, cfg.classify.radius_mm,
                         0.5 * (cfg.classify.slice_min_mm + cfg.classify.slice_max_mm));
    if (!fit.ok) {
      if (pass == 0) out.fit = fit;
      break;
    }
    const double before = pass == 0 ? fit.range_rms_before_mm : out.fit.range_rms_before_mm;
    const double lat_before = pass == 0 ? fit.lateral_rms_before_mm : out.fit.lateral_rms_before_mm;
    out.fit = fit;
    out.fit.range_rms_before_mm = before;  // against the constants we started from
    out.fit.lateral_rms_before_mm = lat_before;
    pass_cfg.device = fit.device;
  }
  return true;
}

std::string device_toml(const DeviceConstants& d) {
  // rounded to what a calibration resolves: 0.01 for the scale, 0.001 for the rest
  const auto round_to = [](double v, double unit) { return std::round(v / unit) * unit; };
  const toml::table t{{"device", toml::table{{"depth_scale_cm", round_to(d.depth_scale_cm, 0.01)},
                                             {"depth_offset_raw", round_to(d.depth_offset_raw, 0.001)},
                                             {"focal_px", round_to(d.focal_px, 0.001)},
                                             {"cx_px", round_to(d.cx_px, 0.001)},
                                             {"cy_px", round_to(d.cy_px, 0.001)}}}};
  std::ostringstream ss;
  ss << toml::toml_formatter{t, toml::format_flags::relaxed_float_precision} << '\n';
  return ss.str();
}

}  // namespace kp
