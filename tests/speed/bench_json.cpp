// The per-frame JSON Lines writer against nlohmann-json writing the same object, on a busy frame (20
// detections, 40 cluster verdicts): why the firmware's writer stays hand-written. No timing is asserted.
#include <benchmark/benchmark.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "kp/json_output.hpp"

namespace kp {
namespace {

FrameResult busy_frame() {
  FrameResult r;
  r.device_timestamp = 123456;
  r.count = 20;
  for (std::size_t i = 0; i < r.count; ++i) {
    Detection& d = r.detections[i];
    d.cls = i % 5 == 0 ? ElementClass::kRobot : ElementClass::kPawn;
    d.has_field = true;
    d.field_x_mm = 1000.0f + 37.3f * static_cast<float>(i);
    d.field_y_mm = 800.0f + 11.1f * static_cast<float>(i);
    d.robot_x_mm = 700.0f + 3.7f * static_cast<float>(i);
    d.robot_y_mm = -200.0f + 9.9f * static_cast<float>(i);
    d.height_mm = 50.6f;
    d.radius_mm = 99.8f;
    d.pixels = 5305;
    d.range_mm = 900.9f;
    d.bearing_deg = -2.54f;
    d.fit_rms_mm = 0.78f;
    d.fit_points = 1940;
  }
  r.floor = {0.00045f, -0.00004f, -0.1f, true, 7619, 1.64f};
  return r;
}

// The same fields as append_frame_json, through nlohmann-json (NaN as null, as the writer does).
std::string nlohmann_line(std::uint32_t index, const FrameResult& r) {
  const auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  nlohmann::ordered_json j = {{"frame", index}, {"device_timestamp", r.device_timestamp}};
  nlohmann::ordered_json dets = nlohmann::ordered_json::array();
  for (const Detection& d : r.view()) {
    nlohmann::ordered_json o = {{"class", class_name(d.cls)}};
    if (d.has_field) o["x_mm"] = num(d.field_x_mm), o["y_mm"] = num(d.field_y_mm);
    o["robot_x_mm"] = num(d.robot_x_mm);
    o["robot_y_mm"] = num(d.robot_y_mm);
    o["height_mm"] = num(d.height_mm);
    o["radius_mm"] = num(d.radius_mm);
    o["pixels"] = d.pixels;
    o["range_mm"] = num(d.range_mm);
    o["bearing_deg"] = num(d.bearing_deg);
    o["fit_rms_mm"] = num(d.fit_rms_mm);
    o["fit_points"] = d.fit_points;
    if (d.cls == ElementClass::kRobot)
      o["nearest_x_mm"] = num(d.nearest_x_mm), o["nearest_y_mm"] = num(d.nearest_y_mm);
    dets.push_back(std::move(o));
  }
  j["detections"] = std::move(dets);
  j["floor"] = {{"fitted", r.floor.fitted}, {"points", r.floor.points}, {"rms_mm", num(r.floor.rms_mm)},
                {"a", num(r.floor.a)},      {"b", num(r.floor.b)},      {"c_mm", num(r.floor.c_mm)}};
  j["walls"] = nlohmann::ordered_json::array();
  j["mask_pixels"] = r.filter.kept;
  j["clusters"] = r.classify.clusters;
  j["dismissed_small"] = r.classify.too_small;
  j["rejected"] = r.classify.rejected;
  j["timing_us"] = {{"floor", r.timing.floor_us},
                    {"filter", r.timing.filter_us},
                    {"label", r.timing.label_us},
                    {"classify", r.timing.classify_us},
                    {"total", r.timing.total_us}};
  return j.dump();
}

void hand_written(benchmark::State& state) {
  const FrameResult r = busy_frame();
  fmt::memory_buffer line;
  line.reserve(64 * 1024);
  for (auto _ : state) {
    line.clear();
    append_frame_json(line, 7, r);
    benchmark::DoNotOptimize(line.data());
  }
  state.counters["bytes"] = static_cast<double>(line.size());
}
BENCHMARK(hand_written);

void with_nlohmann(benchmark::State& state) {
  const FrameResult r = busy_frame();
  std::string line;
  for (auto _ : state) {
    line = nlohmann_line(7, r);
    benchmark::DoNotOptimize(line.data());
  }
  state.counters["bytes"] = static_cast<double>(line.size());
}
BENCHMARK(with_nlohmann);

}  // namespace
}  // namespace kp

BENCHMARK_MAIN();
