// The station bench's calibration per constellation and its figures.
#include "kp/station_score.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "kp/station_fit.hpp"

namespace kp {

namespace {

float median(std::vector<float> v) {
  if (v.empty()) return 0.0f;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

float worst(const std::vector<float>& v) {
  return v.empty() ? 0.0f : *std::max_element(v.begin(), v.end());
}

// The calibration's errors against the simulator's station-truth.toml (none if the file is not there).
void compare_with_truth(const std::string& path, const StationFit& f, StationScore& score) {
  if (!std::filesystem::exists(path)) return;
  try {
    const toml::table t = toml::parse_file(path);
    auto num = [&](const char* key) { return t[key].value<double>().value_or(NAN); };
    const double dyaw = std::remainder(f.yaw_deg - num("yaw_deg"), 360.0);
    score.yaw_error_deg.push_back(static_cast<float>(std::fabs(dyaw)));
    score.tilt_error_deg.push_back(static_cast<float>(
        std::max(std::fabs(f.pitch_deg - num("pitch_deg")), std::fabs(f.roll_deg - num("roll_deg")))));
    score.place_error_mm.push_back(
        static_cast<float>(std::hypot(f.x_mm - num("x_mm"), f.y_mm - num("y_mm"))));
    score.height_error_mm.push_back(static_cast<float>(std::fabs(f.height_mm - num("height_mm"))));
  } catch (const toml::parse_error&) {
    // a bench figure only: an unreadable truth leaves it out
  }
}

}  // namespace

bool calibrate_bench_station(const std::string& dir, const Config& cfg, Config& out, StationScore& score,
                             std::string& error) {
  ++score.tried;
  std::vector<Landmark> marks;
  StationFit fit;
  if (!read_landmarks(dir + "/landmarks.toml", marks, error) ||
      !calibrate_station_from_dump(dir, marks, cfg.device, MountFitConfig{}, fit, error))
    return false;
  if (!fit.ok) {
    error = fmt::format("{}: station calibration failed: {}", dir, fit.error);
    return false;
  }
  ++score.calibrated;
  out = cfg;
  out.station.x_mm = fit.x_mm;
  out.station.y_mm = fit.y_mm;
  out.station.height_mm = fit.height_mm;
  out.station.pitch_deg = fit.pitch_deg;
  out.station.roll_deg = fit.roll_deg;
  out.station.yaw_deg = fit.yaw_deg;
  compare_with_truth(dir + "/station-truth.toml", fit, score);
  return true;
}

void print_station(const StationScore& s) {
  if (!s.tried) return;
  fmt::print("  station: calibrated {} of {} from their landmarks", s.calibrated, s.tried);
  if (!s.yaw_error_deg.empty())
    fmt::print(
        "; against the truth: yaw median {:.2f} deg (worst {:.2f}), tilt {:.2f} deg ({:.2f}), place {:.0f} "
        "mm ({:.0f}), height {:.0f} mm ({:.0f})",
        median(s.yaw_error_deg), worst(s.yaw_error_deg), median(s.tilt_error_deg), worst(s.tilt_error_deg),
        median(s.place_error_mm), worst(s.place_error_mm), median(s.height_error_mm),
        worst(s.height_error_mm));
  fmt::print("\n  station: every visible robot found in {} of {} frames ({:.1f} %)\n", s.all_found_frames,
             s.robot_frames, s.robot_frames ? 100.0 * s.all_found_frames / s.robot_frames : 0.0);
}

}  // namespace kp
