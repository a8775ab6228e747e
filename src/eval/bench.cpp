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
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "kp/calibrate_dump.hpp"
#include "kp/can_encoder.hpp"
#include "kp/config.hpp"
#include "kp/dump_reader.hpp"
#include "kp/field_filter.hpp"
#include "kp/pipeline.hpp"
#include "kp/progress.hpp"
#include "kp/scoring.hpp"
#include "kp/station_score.hpp"
#include "kp/track_score.hpp"
#include "kp/truth.hpp"

namespace kp {

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;
constexpr int kClasses = 6;
constexpr int kMissed = kClasses;  // confusion column for "not detected"
constexpr std::array<double, 4> kRangeEdges = {600.0, 1500.0, 2500.0, 3500.0};
constexpr float kMatchMm = 80.0f;        // an element matches within this (robot frame)
constexpr float kRobotMatchMm = 300.0f;  // a robot's centre is seen from one side: it matches within its size

struct Constellation {
  std::string name;
  int elements = 0;
  int min = 1 << 30, max = 0;
  double sum = 0.0;
  int frames = 0;
};

struct SetScore {
  std::vector<Constellation> constellations;
  std::array<long, kClasses> truths{}, found{};
  std::array<std::array<long, kClasses + 1>, kClasses> confusion{};
  long detections = 0, false_positives = 0, matched = 0, class_correct = 0;
  long hidden_missed = 0;                           ///< mostly hidden elements not detected (allowed)
  long element_detections = 0, false_elements = 0;  ///< game-element detections, those matching no element
  std::array<long, kDebrisKinds> debris{}, debris_as_element{}, debris_as_obstacle{};  ///< per Debris kind
  std::array<std::vector<float>, 3> errors;
  std::vector<float> latency_us;              ///< raw frame in -> CAN frames built, per frame (us)
  int calibration_tried = 0, calibrated = 0;  ///< constellations (with --calibrate)
  std::vector<float> calibration_before_mm, calibration_after_mm;  ///< depth RMS of the calibration fits
  TrackScore track;      ///< the moving robots' tracks (sets with moving objects)
  StationScore station;  ///< the station's calibration and robots found (station sets)
};

// One frame's detections and truth, both in the robot frame of the true pose.
struct FrameMatch {
  std::vector<Detection> detections;
  std::vector<TrueObject> truth;   ///< game elements and robots
  std::vector<TrueObject> debris;  ///< debris (scored apart)
  std::vector<int> truth_index;    ///< per truth, its index in the truth file's objects
  FrameScore score;
};

// Where a printed miss or false detection happened.
struct Place {
  const std::string& dir;
  std::size_t frame;
  bool print;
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

// The sensor as the team calibrated it (calibration/: pawns at known spots, same device), or nominal.
Config constellation_config(const fs::path& dir, const Config& cfg, const BenchOptions& o, SetScore& score) {
  Config con_cfg = cfg;
  if (!o.calibrate) return con_cfg;
  ++score.calibration_tried;
  Truth ct;
  DumpCalibration cal;
  std::string err;
  const fs::path cdir = dir / "calibration";
  if (fs::exists(cdir / "truth.toml") && read_truth((cdir / "truth.toml").string(), ct, err) &&
      calibrate_from_dump({cdir.string(), ct.objects, ct.reported_pose}, cfg, cal, err) && cal.fit.ok) {
    con_cfg.device = cal.fit.device;
    ++score.calibrated;
    score.calibration_before_mm.push_back(static_cast<float>(cal.fit.range_rms_before_mm));
    score.calibration_after_mm.push_back(static_cast<float>(cal.fit.range_rms_after_mm));
  } else if (o.misses) {
    fmt::print("  {}: not calibrated: {}\n", dir.string(), cal.fit.error.empty() ? err : cal.fit.error);
  }
  return con_cfg;
}

// Matches a frame's detections to the truth in the robot frame of the true pose; robots within their size.
FrameMatch match_frame(const FrameResult& r, const std::vector<TrueObject>& truth, const Pose2D& true_pose) {
  FrameMatch m{{r.view().begin(), r.view().end()}, truth, {}, {}, {}};
  for (std::size_t i = 0; i < truth.size(); ++i)
    if (truth[i].debris == Debris::kNone) m.truth_index.push_back(static_cast<int>(i));
  const PoseTransform tf(true_pose);
  for (TrueObject& t : m.truth) tf.to_robot(t.x_mm, t.y_mm, t.x_mm, t.y_mm);
  for (Detection& d : m.detections) {
    d.has_field = true;  // match in the robot frame
    d.field_x_mm = d.robot_x_mm;
    d.field_y_mm = d.robot_y_mm;
  }
  // debris is scored apart: it is not to be found, and nothing of the game may be reported on it
  const auto debris_begin = std::stable_partition(
      m.truth.begin(), m.truth.end(), [](const TrueObject& t) { return t.debris == Debris::kNone; });
  m.debris.assign(debris_begin, m.truth.end());
  m.truth.erase(debris_begin, m.truth.end());
  FrameScore& f = m.score = score_frame(m.detections, m.truth, kMatchMm);
  for (std::size_t i = 0; i < m.truth.size(); ++i) {
    if (m.truth[i].cls != ElementClass::kRobot || f.match_of_truth[i] >= 0) continue;
    for (std::size_t d = 0; d < m.detections.size(); ++d) {
      const Detection& det = m.detections[d];
      const bool used = std::find(f.match_of_truth.begin(), f.match_of_truth.end(), static_cast<int>(d)) !=
                        f.match_of_truth.end();
      if (det.cls != ElementClass::kRobot || used ||
          std::hypot(det.robot_x_mm - m.truth[i].x_mm, det.robot_y_mm - m.truth[i].y_mm) >= kRobotMatchMm)
        continue;
      f.match_of_truth[i] = static_cast<int>(d);
      ++f.matched;
      ++f.class_correct;
      --f.false_positives;
      break;
    }
  }
  return m;
}

// A matched element's position error, in its range bin.
void add_error(SetScore& score, const TrueObject& t, const Detection& d) {
  const double range = std::hypot(t.x_mm, t.y_mm);
  for (std::size_t b = 0; b + 1 < kRangeEdges.size(); ++b)
    if (range >= kRangeEdges[b] && range < kRangeEdges[b + 1])
      score.errors[b].push_back(std::hypot(d.robot_x_mm - t.x_mm, d.robot_y_mm - t.y_mm));
}

// Counts one true object's outcome; returns 1 if it is an element detected with its class.
int tally_truth(SetScore& score, const FrameMatch& m, std::size_t i, const Place& at) {
  const TrueObject& t = m.truth[i];
  const int tc = static_cast<int>(t.cls);
  const int k = m.score.match_of_truth[i];
  if (t.visible < 0.5f && k < 0) {  // mostly hidden: one detection of the right class or none
    ++score.hidden_missed;
    return 0;
  }
  ++score.truths[tc];
  if (k < 0) {
    ++score.confusion[tc][kMissed];
    if (at.print)
      fmt::print("  {} frame {}: missed {} at ({:.0f}, {:.0f}) mm, {:.0f} % visible\n", at.dir, at.frame,
                 class_name(t.cls), t.x_mm, t.y_mm, 100.0f * t.visible);
    return 0;
  }
  const Detection& d = m.detections[static_cast<std::size_t>(k)];
  if (at.print && d.cls != t.cls)
    fmt::print(
        "  {} frame {}: {} at ({:.0f}, {:.0f}) mm ({:.0f} % visible) detected as {} at ({:.0f}, {:.0f})\n",
        at.dir, at.frame, class_name(t.cls), t.x_mm, t.y_mm, 100.0f * t.visible, class_name(d.cls),
        d.robot_x_mm, d.robot_y_mm);
  ++score.confusion[tc][static_cast<int>(d.cls)];
  ++score.matched;
  const bool element = t.cls != ElementClass::kRobot;
  if (element) add_error(score, t, d);
  if (d.cls != t.cls) return 0;
  ++score.found[tc];
  ++score.class_correct;
  return element ? 1 : 0;
}

// The debris whose footprint (grown by 50 mm) holds a detection's centre, or nullptr.
const TrueObject* debris_under(const FrameMatch& m, const Detection& d) {
  for (const TrueObject& t : m.debris)
    if (std::hypot(d.robot_x_mm - t.x_mm, d.robot_y_mm - t.y_mm) <= t.reach_mm + 50.0f) return &t;
  return nullptr;
}

// Counts the detections matching no element or robot: on debris, an obstacle (a robot detection) is right
// and a game element is false; elsewhere every one is false (printed with --misses).
long tally_unmatched(SetScore& score, const FrameMatch& m, const Place& at) {
  long obstacles = 0;
  for (std::size_t d = 0; d < m.detections.size(); ++d) {
    const auto& mt = m.score.match_of_truth;
    if (std::find(mt.begin(), mt.end(), static_cast<int>(d)) != mt.end()) continue;
    const Detection& det = m.detections[d];
    const bool element = det.cls != ElementClass::kRobot;
    score.false_elements += element ? 1 : 0;
    const TrueObject* t = debris_under(m, det);
    if (t) {  // (a person is no obstacle: reported as a robot, it is a false robot)
      auto& count = element ? score.debris_as_element : score.debris_as_obstacle;
      ++count[static_cast<std::size_t>(t->debris)];
      obstacles += element || t->debris == Debris::kPerson ? 0 : 1;
    }
    if (at.print && (element || !t))
      fmt::print("  {} frame {}: false {} at ({:.0f}, {:.0f}) mm{}\n", at.dir, at.frame, class_name(det.cls),
                 det.robot_x_mm, det.robot_y_mm, t ? fmt::format(" (on a {})", debris_name(t->debris)) : "");
  }
  for (const TrueObject& t : m.debris) ++score.debris[static_cast<std::size_t>(t.debris)];
  return obstacles;
}

// Counts a frame: every truth, the false detections, the constellation's row.
void tally_frame(SetScore& score, Constellation& con, const FrameMatch& m, const Place& at) {
  int detected = 0;
  for (std::size_t i = 0; i < m.truth.size(); ++i) detected += tally_truth(score, m, i, at);
  const long obstacles = tally_unmatched(score, m, at);
  for (const Detection& d : m.detections) score.element_detections += d.cls != ElementClass::kRobot ? 1 : 0;
  score.detections += static_cast<long>(m.detections.size());
  score.false_positives += m.score.false_positives - obstacles;
  con.min = std::min(con.min, detected);
  con.max = std::max(con.max, detected);
  con.sum += detected;
  ++con.frames;
}

// The true objects of a frame: those that move where they are in it.
std::vector<TrueObject> frame_objects(const Truth& tr, std::size_t frame) {
  std::vector<TrueObject> out = tr.objects;
  if (frame >= tr.frames.size()) return out;
  for (const MovingTruth& mv : tr.frames[frame].objects) {
    TrueObject& t = out[static_cast<std::size_t>(mv.index)];
    t.x_mm = mv.x_mm;
    t.y_mm = mv.y_mm;
    t.visible = mv.visible;
  }
  return out;
}

// Each moving robot's frame: its true velocity and the robot detection matched to it (by its index).
void observe_tracks(const FrameMatch& m, const FrameState& st,
                    std::map<int, std::vector<TrackObservation>>& tracks) {
  for (const MovingTruth& mv : st.objects) {
    TrackObservation o{mv.vx_mm_s, mv.vy_mm_s, mv.visible >= 0.5f};
    const auto at = std::find(m.truth_index.begin(), m.truth_index.end(), mv.index);
    const int k = at == m.truth_index.end()
                      ? -1
                      : m.score.match_of_truth[static_cast<std::size_t>(at - m.truth_index.begin())];
    if (k >= 0 && m.detections[static_cast<std::size_t>(k)].cls == ElementClass::kRobot) {
      const Detection& d = m.detections[static_cast<std::size_t>(k)];
      o.matched = true;
      o.track_id = d.track_id;
      o.track_age = d.track_age;
      o.vx_mm_s = d.vx_mm_s;
      o.vy_mm_s = d.vy_mm_s;
      o.position_error_mm = std::hypot(d.track_x_mm - mv.x_mm, d.track_y_mm - mv.y_mm);
    }
    tracks[mv.index].push_back(o);
  }
}

// Whether a station frame has a robot at least half visible, and whether every such robot was detected as a
// robot.
void tally_station_frame(StationScore& s, const FrameMatch& m, const FrameState& st) {
  bool any = false, all = true;
  for (const MovingTruth& mv : st.objects) {
    if (mv.visible < 0.5f) continue;
    any = true;
    const auto at = std::find(m.truth_index.begin(), m.truth_index.end(), mv.index);
    const int k = at == m.truth_index.end()
                      ? -1
                      : m.score.match_of_truth[static_cast<std::size_t>(at - m.truth_index.begin())];
    all = all && k >= 0 && m.detections[static_cast<std::size_t>(k)].cls == ElementClass::kRobot;
  }
  s.robot_frames += any ? 1 : 0;
  s.all_found_frames += any && all ? 1 : 0;
}

// The pipeline's config of a constellation, and for a station (landmarks.toml beside its dump) its place
// from its own calibration; false after a message if a station cannot be calibrated.
bool pipeline_config(const fs::path& dir, const Config& cfg, const BenchOptions& o, SetScore& score,
                     Config& out, std::optional<Pose2D>& station) {
  out = constellation_config(dir, cfg, o, score);
  if (!fs::exists(dir / "landmarks.toml")) return true;
  Config calibrated;
  std::string err;
  if (!calibrate_bench_station(dir.string(), out, calibrated, score.station, err)) {
    spdlog::error("{}", err);
    return false;
  }
  out = station_pipeline_config(calibrated);
  station = station_pose(calibrated.station);
  return true;
}

// Replays and scores one constellation's dump; false after a message if it cannot be read.
bool bench_constellation(const fs::path& dir, const Config& cfg, const BenchOptions& o,
                         std::map<std::string, SetScore>& sets) {
  Truth tr;
  DumpReader dump;
  std::string err;
  if (!read_truth((dir / "truth.toml").string(), tr, err) || !dump.open(dir.string(), err)) {
    spdlog::error("{}", err);
    return false;
  }
  SetScore& score = sets[tr.set];
  Config con_cfg;
  std::optional<Pose2D> station;
  if (!pipeline_config(dir, cfg, o, score, con_cfg, station)) return false;
  Pipeline pipeline(con_cfg);
  const CanEncoder encoder(cfg.can);
  std::array<kp_can_frame, kMaxCanFramesPerFrame> can_out{};
  std::vector<std::uint16_t> raw(kPixels);
  Constellation con;
  con.name = dir.filename().string();
  for (const TrueObject& t : tr.objects)
    con.elements += t.cls == ElementClass::kRobot ? 0 : 1;  // (not debris)
  std::size_t frame = 0;
  std::map<int, std::vector<TrackObservation>> tracks;  // per moving robot, its frames
  for (std::size_t k = 0; k < dump.entries().size(); ++k) {
    const DumpEntry& e = dump.entries()[k];
    if (e.kind != DumpEntry::Kind::kDepth) continue;
    std::optional<AccelG> accel;
    if (!DumpReader::read_depth(e, raw.data(), err) || !dump.read_accel_for(k, accel, err)) {
      spdlog::error("{}", err);
      return false;
    }
    // this frame's poses (a moving robot has one per frame)
    const bool moving = frame < tr.frames.size();
    const Pose2D reported = station ? *station : moving ? tr.frames[frame].reported_pose : tr.reported_pose;
    const Pose2D true_pose = moving ? tr.frames[frame].true_pose : tr.true_pose;
    const auto t0 = std::chrono::steady_clock::now();
    const FrameResult& r = pipeline.process(raw.data(), e.device_timestamp, reported, accel);
    encoder.encode_frame(r, CanFrameInfo{}, can_out);
    score.latency_us.push_back(
        std::chrono::duration<float, std::micro>(std::chrono::steady_clock::now() - t0).count());
    const FrameMatch m = match_frame(r, frame_objects(tr, frame), true_pose);
    tally_frame(score, con, m, {dir.string(), frame, o.misses});
    if (moving) observe_tracks(m, tr.frames[frame], tracks);
    if (moving && station) tally_station_frame(score.station, m, tr.frames[frame]);
    ++frame;
  }
  for (const auto& [index, frames] : tracks) score_track(frames, TrackScoreConfig{}, score.track);
  score.constellations.push_back(con);
  return true;
}

// Recall, precision and class accuracy of a set (0..1).
struct Rates {
  double recall, precision, class_accuracy;
};
Rates rates(const SetScore& s) {
  long truths = 0, found = 0;
  for (int k = 0; k < kClasses; ++k) truths += s.truths[k], found += s.found[k];
  return {truths ? static_cast<double>(found) / truths : 0.0,
          s.detections ? static_cast<double>(s.detections - s.false_positives) / s.detections : 1.0,
          s.matched ? static_cast<double>(s.class_correct) / s.matched : 1.0};
}

// The paper's table: detected elements per constellation.
void print_constellations(const std::string& name, const SetScore& s) {
  fmt::print("set {}: {} constellations\n  constellation   elements  min  max  average\n", name,
             s.constellations.size());
  double avg_sum = 0.0, min_sum = 0.0;
  int elements = 0;
  for (const Constellation& c : s.constellations) {
    const double avg = c.frames ? c.sum / c.frames : 0.0;
    fmt::print("  {:<15} {:>8} {:>4} {:>4} {:>8.2f}\n", c.name, c.elements, c.min, c.max, avg);
    avg_sum += avg;
    min_sum += c.min;
    elements += c.elements;
  }
  const auto n = static_cast<double>(s.constellations.size());
  fmt::print("  average detected {:.2f} of {:.1f} ({:.1f} %), average minimum {:.2f}\n", avg_sum / n,
             elements / n, elements ? 100.0 * avg_sum / elements : 0.0, min_sum / n);
}

double element_precision(const SetScore& s) {
  return s.element_detections ? 1.0 - static_cast<double>(s.false_elements) / s.element_detections : 1.0;
}

// What became of the debris, and the precision of the game-element detections (sets with debris).
void print_debris(const SetScore& s) {
  long any = 0;
  for (const long n : s.debris) any += n;
  if (!any) return;
  fmt::print("  game-element precision {:.1f} % ({} false of {} element detections)\n",
             100 * element_precision(s), s.false_elements, s.element_detections);
  for (const Debris d : {Debris::kBox, Debris::kBag, Debris::kFigure, Debris::kPerson}) {
    const auto k = static_cast<std::size_t>(d);
    if (s.debris[k])
      fmt::print("  debris {:<13} {:>5} seen, {} reported as a game element, {} as an obstacle (robot)\n",
                 debris_name(d), s.debris[k], s.debris_as_element[k], s.debris_as_obstacle[k]);
  }
}

// Recall per class and the confusion matrix.
void print_classes(const SetScore& s) {
  const Rates r = rates(s);
  fmt::print("  recall {:.1f} %, precision {:.1f} % ({} false of {} detections), class accuracy {:.1f} %\n",
             100 * r.recall, 100 * r.precision, s.false_positives, s.detections, 100 * r.class_accuracy);
  for (int k = 0; k < kClasses; ++k)
    if (s.truths[k])
      fmt::print("  recall {:<18} {:5.1f} % ({} / {})\n", class_name(static_cast<ElementClass>(k)),
                 100.0 * s.found[k] / s.truths[k], s.found[k], s.truths[k]);
  print_debris(s);
  fmt::print("  confusion (rows: truth; columns: pawn two king k+p k+2p robot missed)\n");
  for (int k = 0; k < kClasses; ++k) {
    if (!s.truths[k]) continue;
    std::string row;
    for (int j = 0; j <= kClasses; ++j) row += fmt::format(" {:>5}", s.confusion[k][j]);
    fmt::print("  {:<18}{}\n", class_name(static_cast<ElementClass>(k)), row);
  }
}

// Position error by range, calibration and latency.
void print_errors(const SetScore& s) {
  for (std::size_t b = 0; b < s.errors.size(); ++b)
    fmt::print("  position error {:.1f}-{:.1f} m: median {:.1f} mm, p90 {:.1f} mm ({} matches)\n",
               kRangeEdges[b] / 1000, kRangeEdges[b + 1] / 1000, percentile(s.errors[b], 0.5),
               percentile(s.errors[b], 0.9), s.errors[b].size());
  if (s.calibration_tried)
    fmt::print(
        "  calibrated {} of {} constellations from their calibration dumps (depth RMS on the known "
        "pawns: median {:.1f} mm before, {:.1f} mm after)\n",
        s.calibrated, s.calibration_tried, percentile(s.calibration_before_mm, 0.5),
        percentile(s.calibration_after_mm, 0.5));
  fmt::print("  latency (raw frame in to CAN frames built, this machine): median {:.0f} us, p99 {:.0f} us\n",
             percentile(s.latency_us, 0.5), percentile(s.latency_us, 0.99));
}

// All velocity errors of a tracking score, every speed together.
std::vector<float> all_velocity_errors(const TrackScore& t) {
  std::vector<float> all;
  for (const auto& bin : t.velocity_error_mm_s) all.insert(all.end(), bin.begin(), bin.end());
  return all;
}

double per_100_frames(long n, long frames) {
  return frames ? 100.0 * static_cast<double>(n) / frames : 0.0;
}

// The moving robots' tracks: velocity error by speed, continuity, latency after a start (tracking sets).
void print_tracking(const TrackScore& t) {
  if (!t.robot_frames) return;
  fmt::print(
      "  tracks: {} of {} robot frames tracked; {:.2f} id switches and {:.2f} fragmentations per 100\n",
      t.tracked_frames, t.robot_frames, per_100_frames(t.id_switches, t.robot_frames),
      per_100_frames(t.fragmentations, t.robot_frames));
  double low = 0.0;
  for (std::size_t b = 0; b < t.velocity_error_mm_s.size(); ++b) {
    const double top = kSpeedBinTopsMmS[b];
    fmt::print("  velocity error at {}: median {:.0f} mm/s, p90 {:.0f} mm/s ({} frames)\n",
               top > 1e8 ? fmt::format("{:.2f} m/s and more", low / 1000)
                         : fmt::format("{:.2f}-{:.2f} m/s", low / 1000, top / 1000),
               percentile(t.velocity_error_mm_s[b], 0.5), percentile(t.velocity_error_mm_s[b], 0.9),
               t.velocity_error_mm_s[b].size());
    low = top;
  }
  const std::vector<float> all = all_velocity_errors(t);
  fmt::print("  velocity error, all speeds: median {:.0f} mm/s, p90 {:.0f} mm/s\n", percentile(all, 0.5),
             percentile(all, 0.9));
  fmt::print("  track centre error: median {:.0f} mm, p90 {:.0f} mm\n", percentile(t.position_error_mm, 0.5),
             percentile(t.position_error_mm, 0.9));
  fmt::print(
      "  starts of motion: {}, right within 5 frames and after: {}; frames to right: median {:.0f}, "
      "p90 {:.0f} ({} never)\n",
      t.motion_starts, t.starts_within_target, percentile(t.start_latency_frames, 0.5),
      percentile(t.start_latency_frames, 0.9),
      t.motion_starts - static_cast<long>(t.start_latency_frames.size()));
}

// The station's figures as JSON (null for a set without landmarks).
Json station_json(const StationScore& s) {
  if (!s.tried) return nullptr;
  return {
      {"calibrated", s.calibrated},
      {"tried", s.tried},
      {"yaw_error_deg",
       {{"median", percentile(s.yaw_error_deg, 0.5)}, {"max", percentile(s.yaw_error_deg, 1.0)}}},
      {"place_error_mm",
       {{"median", percentile(s.place_error_mm, 0.5)}, {"max", percentile(s.place_error_mm, 1.0)}}},
      {"robot_frames", s.robot_frames},
      {"all_found_frames", s.all_found_frames},
      {"all_found_share", s.robot_frames ? static_cast<double>(s.all_found_frames) / s.robot_frames : 0.0}};
}

// The tracking score as JSON (null without moving robots).
Json tracking_json(const TrackScore& t) {
  if (!t.robot_frames) return nullptr;
  Json bins = Json::array();
  double low = 0.0;
  for (std::size_t b = 0; b < t.velocity_error_mm_s.size(); ++b) {
    const auto& v = t.velocity_error_mm_s[b];
    bins.push_back({{"from_mm_s", low},
                    {"to_mm_s", kSpeedBinTopsMmS[b] > 1e8 ? Json(nullptr) : Json(kSpeedBinTopsMmS[b])},
                    {"median_mm_s", percentile(v, 0.5)},
                    {"p90_mm_s", percentile(v, 0.9)},
                    {"n", v.size()}});
    low = kSpeedBinTopsMmS[b];
  }
  const std::vector<float> all = all_velocity_errors(t);
  return {{"robot_frames", t.robot_frames},
          {"tracked_frames", t.tracked_frames},
          {"id_switches_per_100", per_100_frames(t.id_switches, t.robot_frames)},
          {"fragmentations_per_100", per_100_frames(t.fragmentations, t.robot_frames)},
          {"velocity_error", {{"median_mm_s", percentile(all, 0.5)}, {"p90_mm_s", percentile(all, 0.9)}}},
          {"velocity_error_by_speed", bins},
          {"position_error",
           {{"median_mm", percentile(t.position_error_mm, 0.5)},
            {"p90_mm", percentile(t.position_error_mm, 0.9)}}},
          {"motion_starts", t.motion_starts},
          {"starts_within_5_frames", t.starts_within_target},
          {"start_latency_frames",
           {{"median", percentile(t.start_latency_frames, 0.5)},
            {"p90", percentile(t.start_latency_frames, 0.9)}}}};
}

// Per debris kind: frames seen, reported as a game element, as an obstacle.
Json debris_json(const SetScore& s) {
  Json out = Json::object();
  for (const Debris d : {Debris::kBox, Debris::kBag, Debris::kFigure, Debris::kPerson}) {
    const auto k = static_cast<std::size_t>(d);
    if (s.debris[k])
      out[std::string(debris_name(d))] = {{"seen", s.debris[k]},
                                          {"as_element", s.debris_as_element[k]},
                                          {"as_obstacle", s.debris_as_obstacle[k]}};
  }
  return out;
}

// A set's results as JSON (the bench's --json file, read by the bench check and the sweep).
Json set_json(const std::string& name, const SetScore& s) {
  Json cons = Json::array();
  for (const Constellation& c : s.constellations)
    cons.push_back({{"name", c.name},
                    {"elements", c.elements},
                    {"min", c.min},
                    {"max", c.max},
                    {"average", c.frames ? c.sum / c.frames : 0.0}});
  Json by_class = Json::object();
  for (int k = 0; k < kClasses; ++k)
    if (s.truths[k])
      by_class[std::string(class_name(static_cast<ElementClass>(k)))] =
          static_cast<double>(s.found[k]) / static_cast<double>(s.truths[k]);
  Json by_range = Json::array();
  std::vector<float> all;
  for (std::size_t b = 0; b < s.errors.size(); ++b) {
    by_range.push_back({{"from_mm", kRangeEdges[b]},
                        {"to_mm", kRangeEdges[b + 1]},
                        {"median_mm", percentile(s.errors[b], 0.5)},
                        {"p90_mm", percentile(s.errors[b], 0.9)},
                        {"n", s.errors[b].size()}});
    all.insert(all.end(), s.errors[b].begin(), s.errors[b].end());
  }
  const Rates r = rates(s);
  return {
      {"set", name},
      {"constellations", cons},
      {"recall", r.recall},
      {"precision", r.precision},
      {"class_accuracy", r.class_accuracy},
      {"calibrated", s.calibrated},
      {"hidden_missed", s.hidden_missed},
      {"false_positives", s.false_positives},
      {"detections", s.detections},
      {"element_precision", element_precision(s)},
      {"false_elements", s.false_elements},
      {"element_detections", s.element_detections},
      {"debris", debris_json(s)},
      {"recall_by_class", by_class},
      {"position_error_by_range", by_range},
      {"position_error", {{"median_mm", percentile(all, 0.5)}, {"p90_mm", percentile(all, 0.9)}}},
      {"latency_us", {{"median", percentile(s.latency_us, 0.5)}, {"p99", percentile(s.latency_us, 0.99)}}},
      {"tracking", tracking_json(s.track)},
      {"station", station_json(s.station)}};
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
  std::map<std::string, SetScore> sets;
  Progress progress("bench", "constellations", dirs.size());  // (on a terminal only)
  for (const fs::path& dir : dirs) {
    if (!bench_constellation(dir, cfg, o, sets)) return 1;
    progress.step();
  }
  progress.finish();
  Json json = {{"sets", Json::array()}};
  for (const auto& [name, s] : sets) {
    print_constellations(name, s);
    print_classes(s);
    print_errors(s);
    print_tracking(s.track);
    print_station(s.station);
    json["sets"].push_back(set_json(name, s));
  }
  if (o.json.empty()) return 0;
  std::ofstream f(o.json);
  f << json.dump() << '\n';
  if (!f.flush()) {
    spdlog::error("cannot write {}", o.json);
    return 2;
  }
  return 0;
}

}  // namespace kp
