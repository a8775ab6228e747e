// Calibration run: replay a dump of known elements, match detections to them, fit the device constants.
#include "kp/calibrate_dump.hpp"

#include <fmt/format.h>

#include <cmath>

#include "kp/dump_reader.hpp"
#include "kp/field_filter.hpp"
#include "kp/pipeline.hpp"

namespace kp {

bool calibrate_from_dump(const std::string& dump_dir, const std::vector<TrueObject>& known,
                         const Pose2D& pose, const Config& cfg, DumpCalibration& out, std::string& error,
                         float match_mm, int passes) {
  out = {};
  DumpReader dump;
  if (!dump.open(dump_dir, error)) return false;
  const PoseTransform tf(pose);
  std::vector<TrueObject> in_robot = known;
  for (TrueObject& t : in_robot) tf.to_robot(t.x_mm, t.y_mm, t.x_mm, t.y_mm);
  for (const TrueObject& t : in_robot) out.known += t.x_mm > 0.0f ? 1 : 0;
  // Each pass replays with the constants of the one before: the floor fit, the slice heights and the circle
  // fits move with the constants, so a second and third pass take up what the straight lines leave.
  Config pass_cfg = cfg;
  std::vector<std::uint16_t> raw(kPixels);
  std::vector<CalibrationSample> samples;
  for (int pass = 0; pass < passes; ++pass) {
    Pipeline pipeline(pass_cfg);
    samples.clear();
    out.frames = 0;
    for (const DumpEntry& e : dump.entries()) {
      if (e.kind != DumpEntry::Kind::kDepth) continue;
      if (!DumpReader::read_depth(e, raw.data(), error)) return false;
      ++out.frames;
      const FrameResult& r = pipeline.process(raw.data(), e.device_timestamp, pose);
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
    out.matched = static_cast<int>(samples.size());
    const DeviceCalibration fit =
        calibrate_device(pass_cfg.device, pass_cfg.mount, samples, cfg.classify.radius_mm,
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
  return fmt::format(
      "[device]\ndepth_scale_cm = {:.2f}\ndepth_offset_raw = {:.3f}\nfocal_px = {:.3f}\ncx_px = {:.3f}\n"
      "cy_px = {:.3f}\n",
      d.depth_scale_cm, d.depth_offset_raw, d.focal_px, d.cx_px, d.cy_px);
}

}  // namespace kp
