// The JSON Lines writer gives valid JSON in every case: NaN and infinities as null, strings escaped.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "kp/json_output.hpp"

namespace kp {
namespace {

nlohmann::json parse(const fmt::memory_buffer& b) {
  return nlohmann::json::parse(std::string(b.data(), b.size()));  // throws on anything but JSON
}

TEST(JsonOutput, NonFiniteNumbersAreNull) {
  FrameResult r;
  r.count = 1;
  r.detections[0].cls = ElementClass::kRobot;
  r.detections[0].fit_rms_mm = std::numeric_limits<float>::quiet_NaN();
  r.detections[0].range_mm = std::numeric_limits<float>::infinity();
  r.detections[0].nearest_x_mm = -std::numeric_limits<float>::infinity();
  r.detections[0].robot_x_mm = 1234.56f;
  r.floor.rms_mm = std::numeric_limits<float>::quiet_NaN();
  fmt::memory_buffer b;
  append_frame_json(b, 7, r);
  const nlohmann::json j = parse(b);
  const nlohmann::json& d = j["detections"][0];
  EXPECT_TRUE(d["fit_rms_mm"].is_null());
  EXPECT_TRUE(d["range_mm"].is_null());
  EXPECT_TRUE(d["nearest_x_mm"].is_null());
  EXPECT_DOUBLE_EQ(d["robot_x_mm"].get<double>(), 1234.6);
  EXPECT_EQ(d["class"], "robot");
  EXPECT_TRUE(j["floor"]["rms_mm"].is_null());
  EXPECT_EQ(j["frame"], 7);
}

TEST(JsonOutput, VerdictsWithNonFiniteValuesParse) {
  FrameResult r;
  fmt::memory_buffer b;
  append_frame_json(b, 0, r);
  b.resize(b.size() - 1);
  ClusterVerdict v;
  v.rms_mm = std::numeric_limits<float>::quiet_NaN();
  v.radius_mm = std::numeric_limits<float>::infinity();
  const ClusterVerdict vs[] = {v, v};
  append_verdicts_json(b, vs);
  b.push_back('}');
  const nlohmann::json j = parse(b);
  ASSERT_EQ(j["clusters_debug"].size(), 2u);
  EXPECT_TRUE(j["clusters_debug"][1]["rms_mm"].is_null());
  EXPECT_TRUE(j["clusters_debug"][1]["radius_mm"].is_null());
}

TEST(JsonOutput, AnErrorLineEscapesQuotesBackslashesAndControlCharacters) {
  const std::string error = "dump: \"d-1.pgm\" \\ truncated\n\tat byte \x01 3";
  fmt::memory_buffer b;
  append_error_json(b, 3, 42, error);
  const nlohmann::json j = parse(b);
  EXPECT_EQ(j["error"].get<std::string>(), error);
  EXPECT_EQ(j["device_timestamp"], 42);
  EXPECT_TRUE(j["detections"].empty());
}

}  // namespace
}  // namespace kp
