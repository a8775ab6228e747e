// station calibrate: reads the landmarks and the dump, fits the station, reports the pose and each landmark.
#include "station.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <vector>

#include "kp/config.hpp"
#include "kp/station_fit.hpp"
#include "replay.hpp"

namespace kp {

namespace {

// The text report: the pose, then a line per landmark.
std::string report_text(const StationArgs& a, std::span<const Landmark> lm, const StationFit& f) {
  std::string s = fmt::format(
      "# The station seen from {} landmarks (kinect-perception station calibrate {}); field frame, mm and "
      "degrees.\n# Put it in the station's config: kinect-perception station --config FILE.\n[station]\n"
      "x_mm = {:.1f}\ny_mm = {:.1f}\nheight_mm = {:.1f}\npitch_deg = {:.2f}\nroll_deg = {:.2f}\n"
      "yaw_deg = {:.2f}\n# landmark residual RMS {:.1f} mm; {}\n",
      lm.size(), a.dump_dir, f.x_mm, f.y_mm, f.height_mm, f.pitch_deg, f.roll_deg, f.yaw_deg, f.rms_mm,
      f.floor_refined ? fmt::format("tilt and height from the floor (RMS {:.1f} mm)", f.floor.rms_mm)
                      : "too little floor seen: tilt and height from the landmarks alone");
  s += "# landmark  pixel            field (mm)            residual (mm)\n";
  for (std::size_t i = 0; i < lm.size(); ++i)
    s += fmt::format("# {:>3}  ({:6.1f}, {:6.1f})  ({:7.1f}, {:7.1f}, {:5.1f})  {:8.1f}{}\n", i + 1,
                     lm[i].u_px, lm[i].v_px, lm[i].x_mm, lm[i].y_mm, lm[i].z_mm, f.residual_mm[i],
                     f.rejected[i] ? "  rejected: not where the others put it" : "");
  return s;
}

std::string report_json(std::span<const Landmark> lm, const StationFit& f) {
  std::string marks;
  for (std::size_t i = 0; i < lm.size(); ++i)
    marks += fmt::format(
        "{}{{\"u_px\": {:.2f}, \"v_px\": {:.2f}, \"x_mm\": {:.1f}, \"y_mm\": {:.1f}, \"z_mm\": {:.1f}, "
        "\"residual_mm\": {:.2f}, \"rejected\": {}}}",
        i ? ", " : "", lm[i].u_px, lm[i].v_px, lm[i].x_mm, lm[i].y_mm, lm[i].z_mm, f.residual_mm[i],
        f.rejected[i] ? "true" : "false");
  return fmt::format(
      "{{\"x_mm\": {:.1f}, \"y_mm\": {:.1f}, \"height_mm\": {:.1f}, \"pitch_deg\": {:.3f}, \"roll_deg\": "
      "{:.3f}, \"yaw_deg\": {:.3f}, \"rms_mm\": {:.2f}, \"floor_refined\": {}, \"landmarks\": [{}]}}\n",
      f.x_mm, f.y_mm, f.height_mm, f.pitch_deg, f.roll_deg, f.yaw_deg, f.rms_mm,
      f.floor_refined ? "true" : "false", marks);
}

}  // namespace

int station_calibrate(const StationArgs& a, std::string& text) {
  Config cfg;
  std::string err;
  if (!a.config.empty() && !load_config_file(a.config, cfg, err)) {
    spdlog::error("{}", err);
    return kExitArgs;
  }
  std::vector<Landmark> lm;
  if (!read_landmarks(a.landmarks, lm, err)) {
    spdlog::error("{}", err);
    return kExitArgs;
  }
  StationFit f;
  if (!calibrate_station_from_dump(a.dump_dir, lm, cfg.device, MountFitConfig{}, f, err)) {
    spdlog::error("station calibrate: {}", err);
    return kExitDump;
  }
  if (!f.ok) {
    spdlog::error("station calibrate: {} (the file has {})", f.error, lm.size());
    return kExitDump;
  }
  text = a.json ? report_json(lm, f) : report_text(a, lm, f);
  return kExitOk;
}

}  // namespace kp
