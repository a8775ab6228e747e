// The bench: per constellation and frame, one-to-one matches within 80 mm in the robot frame; per set the
// paper's table (min / max / average detected per constellation), recall per class, precision, a confusion
// matrix and the position error by range.
#include "kp/bench.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>

#include "kp/calibrate_dump.hpp"
#include "kp/can_encoder.hpp"
#include "kp/config.hpp"
#include "kp/dump_reader.hpp"
#include "kp/field_filter.hpp"
#include "kp/pipeline.hpp"
#include "kp/scoring.hpp"
#include "kp/truth.hpp"

namespace kp {

namespace {

namespace fs = std::filesystem;
constexpr int kClasses = 6;
constexpr int kMissed = kClasses;  // confusion column for "not detected"
const double kRangeEdges[] = {600.0, 1500.0, 2500.0, 3500.0};

struct Constellation {
  std::string name;
  int elements = 0;
  int min = 1 << 30, max = 0;
  double sum = 0.0;
  int frames = 0;
};

struct SetScore {
  std::vector<Constellation> constellations;
  long truths[kClasses] = {}, found[kClasses] = {};
  long confusion[kClasses][kClasses + 1] = {};
  long detections = 0, false_positives = 0, matched = 0, class_correct = 0;
  long hidden_missed = 0;  ///< mostly hidden elements not detected (allowed)
  std::vector<float> errors[3];
  std::vector<float> latency_us;              ///< raw frame in -> CAN frames built, per frame (us)
  int calibration_tried = 0, calibrated = 0;  ///< constellations (with --calibrate)
  std::vector<float> calibration_before_mm, calibration_after_mm;  ///< depth RMS of the calibration fits
};

float percentile(std::vector<float> v, double q) {
  if (v.empty()) return 0.0f;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

std::vector<fs::path> constellation_dirs(const std::vector<std::string>& args) {
  std::vector<fs::path> out;
  for (const std::string& a : args) {
    if (fs::exists(fs::path(a) / "truth.toml")) {
      out.emplace_back(a);
      continue;
    }
    std::vector<fs::path> sub;
    if (fs::is_directory(a))
      for (const auto& e : fs::directory_iterator(a))
        if (e.is_directory() && fs::exists(e.path() / "truth.toml")) sub.push_back(e.path());
    std::sort(sub.begin(), sub.end());
    out.insert(out.end(), sub.begin(), sub.end());
  }
  return out;
}

}  // namespace

int run_bench(const BenchOptions& o) {
  Config cfg;
  std::string err;
  if (!o.config.empty() && !load_config_file(o.config, cfg, err)) {
    spdlog::error("{}", err);
    return 2;
  }
  const std::vector<fs::path> dirs = constellation_dirs(o.dirs);
  if (dirs.empty()) {
    spdlog::error("bench: no constellation (a directory with truth.toml) in the arguments");
    return 2;
  }
  const CanEncoder encoder(cfg.can);
  std::array<kp_can_frame, kMaxCanFramesPerFrame> can_out{};
  std::vector<std::uint16_t> raw(kPixels);
  std::map<std::string, SetScore> sets;
  for (const fs::path& dir : dirs) {
    Truth tr;
    if (!read_truth((dir / "truth.toml").string(), tr, err)) {
      spdlog::error("{}", err);
      return 1;
    }
    const std::string& set = tr.set;
    const std::vector<TrueObject>& truth = tr.objects;
    DumpReader dump;
    if (!dump.open(dir.string(), err)) {
      spdlog::error("{}", err);
      return 1;
    }
    SetScore& score = sets[set];
    // the sensor as the team calibrated it (calibration/: pawns at known spots, same device), or nominal
    Config con_cfg = cfg;
    if (o.calibrate) {
      ++score.calibration_tried;
      Truth ct;
      DumpCalibration cal;
      const fs::path cdir = dir / "calibration";
      if (fs::exists(cdir / "truth.toml") && read_truth((cdir / "truth.toml").string(), ct, err) &&
          calibrate_from_dump(cdir.string(), ct.objects, ct.reported_pose, cfg, cal, err) && cal.fit.ok) {
        con_cfg.device = cal.fit.device;
        ++score.calibrated;
        score.calibration_before_mm.push_back(static_cast<float>(cal.fit.range_rms_before_mm));
        score.calibration_after_mm.push_back(static_cast<float>(cal.fit.range_rms_after_mm));
      } else if (o.misses) {
        fmt::print("  {}: not calibrated: {}\n", dir.string(), cal.fit.error.empty() ? err : cal.fit.error);
      }
    }
    Pipeline pipeline(con_cfg);
    Constellation con;
    con.name = dir.filename().string();
    for (const TrueObject& t : truth) con.elements += t.cls == ElementClass::kRobot ? 0 : 1;
    std::size_t frame_index = 0;
    for (const DumpEntry& e : dump.entries()) {
      if (e.kind != DumpEntry::Kind::kDepth) continue;
      if (!DumpReader::read_depth(e, raw.data(), err)) {
        spdlog::error("{}", err);
        return 1;
      }
      // this frame's poses (a moving robot has one per frame), and the truth in its true robot frame
      const bool moving = frame_index < tr.frames.size();
      const Pose2D reported = moving ? tr.frames[frame_index].reported_pose : tr.reported_pose;
      const Pose2D true_pose = moving ? tr.frames[frame_index].true_pose : tr.true_pose;
      ++frame_index;
      std::vector<TrueObject> robot_truth = truth;
      const float c = std::cos(true_pose.heading_rad), sn = std::sin(true_pose.heading_rad);
      for (TrueObject& t : robot_truth) field_to_robot(true_pose, t.x_mm, t.y_mm, c, sn, t.x_mm, t.y_mm);
      const auto t0 = std::chrono::steady_clock::now();
      const FrameResult& r = pipeline.process(raw.data(), e.device_timestamp, reported);
      encoder.encode_frame(r, CanFrameInfo{}, can_out);
      score.latency_us.push_back(
          std::chrono::duration<float, std::micro>(std::chrono::steady_clock::now() - t0).count());
      std::vector<Detection> in_robot(r.view().begin(), r.view().end());
      for (Detection& d : in_robot) {
        d.has_field = true;  // match in the robot frame
        d.field_x_mm = d.robot_x_mm;
        d.field_y_mm = d.robot_y_mm;
      }
      const float radius = 80.0f;
      FrameScore f = score_frame(in_robot, robot_truth, radius);
      // a robot's centre is seen from one side: it matches within its own size
      for (std::size_t i = 0; i < robot_truth.size(); ++i) {
        if (robot_truth[i].cls != ElementClass::kRobot || f.match_of_truth[i] >= 0) continue;
        for (std::size_t d = 0; d < in_robot.size(); ++d) {
          if (in_robot[d].cls != ElementClass::kRobot) continue;
          if (std::hypot(in_robot[d].robot_x_mm - robot_truth[i].x_mm,
                         in_robot[d].robot_y_mm - robot_truth[i].y_mm) < 300.0f) {
            bool used = false;
            for (int m : f.match_of_truth) used = used || m == static_cast<int>(d);
            if (used) continue;
            f.match_of_truth[i] = static_cast<int>(d);
            ++f.matched;
            ++f.class_correct;
            --f.false_positives;
            break;
          }
        }
      }
      int detected = 0;
      for (std::size_t i = 0; i < robot_truth.size(); ++i) {
        const int tc = static_cast<int>(robot_truth[i].cls);
        const int m = f.match_of_truth[i];
        // mostly hidden (under half of it in view): one detection of the right class or none
        const bool required = robot_truth[i].visible >= 0.5f;
        if (!required && m < 0) {
          ++score.hidden_missed;
          continue;
        }
        ++score.truths[tc];
        if (m < 0) {
          ++score.confusion[tc][kMissed];
          if (o.misses)
            fmt::print("  {} frame {}: missed {} at ({:.0f}, {:.0f}) mm, {:.0f} % visible\n", dir.string(),
                       frame_index - 1, class_name(robot_truth[i].cls), robot_truth[i].x_mm,
                       robot_truth[i].y_mm, 100.0f * robot_truth[i].visible);
          continue;
        }
        const Detection& d = in_robot[static_cast<std::size_t>(m)];
        if (o.misses && d.cls != robot_truth[i].cls)
          fmt::print(
              "  {} frame {}: {} at ({:.0f}, {:.0f}) mm ({:.0f} % visible) detected as {} at ({:.0f}, "
              "{:.0f})\n",
              dir.string(), frame_index - 1, class_name(robot_truth[i].cls), robot_truth[i].x_mm,
              robot_truth[i].y_mm, 100.0f * robot_truth[i].visible, class_name(d.cls), d.robot_x_mm,
              d.robot_y_mm);
        ++score.confusion[tc][static_cast<int>(d.cls)];
        ++score.matched;
        if (static_cast<int>(d.cls) == tc) {
          ++score.found[tc];
          ++score.class_correct;
          if (robot_truth[i].cls != ElementClass::kRobot) ++detected;
        }
        if (robot_truth[i].cls == ElementClass::kRobot) continue;
        const double range = std::hypot(robot_truth[i].x_mm, robot_truth[i].y_mm);
        for (int b = 0; b < 3; ++b)
          if (range >= kRangeEdges[b] && range < kRangeEdges[b + 1])
            score.errors[b].push_back(
                std::hypot(d.robot_x_mm - robot_truth[i].x_mm, d.robot_y_mm - robot_truth[i].y_mm));
      }
      if (o.misses) {
        for (std::size_t d = 0; d < in_robot.size(); ++d) {
          if (std::find(f.match_of_truth.begin(), f.match_of_truth.end(), static_cast<int>(d)) !=
              f.match_of_truth.end())
            continue;
          fmt::print("  {} frame {}: false {} at ({:.0f}, {:.0f}) mm\n", dir.string(), frame_index - 1,
                     class_name(in_robot[d].cls), in_robot[d].robot_x_mm, in_robot[d].robot_y_mm);
        }
      }
      score.detections += static_cast<long>(in_robot.size());
      score.false_positives += f.false_positives;
      con.min = std::min(con.min, detected);
      con.max = std::max(con.max, detected);
      con.sum += detected;
      ++con.frames;
    }
    score.constellations.push_back(con);
  }

  std::string json = "{\"sets\": [";
  bool first_set = true;
  for (const auto& [name, s] : sets) {
    fmt::print("set {}: {} constellations\n  constellation   elements  min  max  average\n", name,
               s.constellations.size());
    double avg_sum = 0.0, min_sum = 0.0;
    int elements = 0;
    std::string cons_json;
    for (const Constellation& c : s.constellations) {
      const double avg = c.frames ? c.sum / c.frames : 0.0;
      fmt::print("  {:<15} {:>8} {:>4} {:>4} {:>8.2f}\n", c.name, c.elements, c.min, c.max, avg);
      avg_sum += avg;
      min_sum += c.min;
      elements += c.elements;
      cons_json += fmt::format(
          "{}{{\"name\": \"{}\", \"elements\": {}, \"min\": {}, \"max\": {}, \"average\": {:.3f}}}",
          cons_json.empty() ? "" : ", ", c.name, c.elements, c.min, c.max, avg);
    }
    const double n = static_cast<double>(s.constellations.size());
    long truths = 0, found = 0;
    for (int k = 0; k < kClasses; ++k) truths += s.truths[k], found += s.found[k];
    const double recall = truths ? 100.0 * found / truths : 0.0;
    const double precision = s.detections ? 100.0 * (s.detections - s.false_positives) / s.detections : 100.0;
    const double class_acc = s.matched ? 100.0 * s.class_correct / s.matched : 100.0;
    fmt::print("  average detected {:.2f} of {:.1f} ({:.1f} %), average minimum {:.2f}\n", avg_sum / n,
               elements / n, elements ? 100.0 * avg_sum / elements : 0.0, min_sum / n);
    fmt::print("  recall {:.1f} %, precision {:.1f} % ({} false of {} detections), class accuracy {:.1f} %\n",
               recall, precision, s.false_positives, s.detections, class_acc);
    std::string per_class;
    for (int k = 0; k < kClasses; ++k) {
      if (!s.truths[k]) continue;
      fmt::print("  recall {:<18} {:5.1f} % ({} / {})\n", class_name(static_cast<ElementClass>(k)),
                 100.0 * s.found[k] / s.truths[k], s.found[k], s.truths[k]);
      per_class += fmt::format("{}\"{}\": {:.4f}", per_class.empty() ? "" : ", ",
                               class_name(static_cast<ElementClass>(k)),
                               static_cast<double>(s.found[k]) / s.truths[k]);
    }
    fmt::print("  confusion (rows: truth; columns: pawn two king k+p k+2p robot missed)\n");
    for (int k = 0; k < kClasses; ++k) {
      if (!s.truths[k]) continue;
      std::string row;
      for (int j = 0; j <= kClasses; ++j) row += fmt::format(" {:>5}", s.confusion[k][j]);
      fmt::print("  {:<18}{}\n", class_name(static_cast<ElementClass>(k)), row);
    }
    std::vector<float> all_errors;
    for (const auto& e : s.errors) all_errors.insert(all_errors.end(), e.begin(), e.end());
    std::string err_json;
    for (int b = 0; b < 3; ++b) {
      fmt::print("  position error {:.1f}-{:.1f} m: median {:.1f} mm, p90 {:.1f} mm ({} matches)\n",
                 kRangeEdges[b] / 1000, kRangeEdges[b + 1] / 1000, percentile(s.errors[b], 0.5),
                 percentile(s.errors[b], 0.9), s.errors[b].size());
      err_json += fmt::format(
          "{}{{\"from_mm\": {}, \"to_mm\": {}, \"median_mm\": {:.2f}, \"p90_mm\": {:.2f}, \"n\": {}}}",
          b ? ", " : "", kRangeEdges[b], kRangeEdges[b + 1], percentile(s.errors[b], 0.5),
          percentile(s.errors[b], 0.9), s.errors[b].size());
    }
    if (s.calibration_tried)
      fmt::print(
          "  calibrated {} of {} constellations from their calibration dumps (depth RMS on the known "
          "pawns: median {:.1f} mm before, {:.1f} mm after)\n",
          s.calibrated, s.calibration_tried, percentile(s.calibration_before_mm, 0.5),
          percentile(s.calibration_after_mm, 0.5));
    fmt::print(
        "  latency (raw frame in to CAN frames built, this machine): median {:.0f} us, p99 {:.0f} us\n",
        percentile(s.latency_us, 0.5), percentile(s.latency_us, 0.99));
    json += fmt::format(
        "{}{{\"set\": \"{}\", \"constellations\": [{}], \"recall\": {:.4f}, \"precision\": {:.4f}, "
        "\"class_accuracy\": {:.4f}, \"calibrated\": {}, \"hidden_missed\": {}, \"false_positives\": {}, "
        "\"detections\": {}, "
        "\"recall_by_class\": "
        "{{{}}}, "
        "\"position_error_by_range\": [{}], \"position_error\": {{\"median_mm\": {:.2f}, \"p90_mm\": "
        "{:.2f}}}, "
        "\"latency_us\": {{\"median\": {:.1f}, \"p99\": {:.1f}}}}}",
        first_set ? "" : ", ", name, cons_json, recall / 100, precision / 100, class_acc / 100, s.calibrated,
        s.hidden_missed, s.false_positives, s.detections, per_class, err_json, percentile(all_errors, 0.5),
        percentile(all_errors, 0.9), percentile(s.latency_us, 0.5), percentile(s.latency_us, 0.99));
    first_set = false;
  }
  json += "]}\n";
  if (!o.json.empty()) {
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(o.json.c_str(), "w"), &std::fclose);
    if (!f || std::fputs(json.c_str(), f.get()) < 0) {
      spdlog::error("cannot write {}", o.json);
      return 2;
    }
  }
  return 0;
}

}  // namespace kp
