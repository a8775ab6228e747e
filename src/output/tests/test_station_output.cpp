// The station's JSON StationLines and CSV: robots only, at their track's place, the header once.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "kp/station_output.hpp"

namespace kp {
namespace {

struct StationLines : LineSink {
  std::string text;
  bool line(std::string_view t) override {
    text.append(t);
    return true;
  }
};

// A frame with a pawn, a tracked robot and a robot not tracked yet.
FrameResult sample_frame() {
  FrameResult r;
  r.device_timestamp = 1234;
  r.classify.people = 2;
  r.detections[0].cls = ElementClass::kPawn;
  Detection& a = r.detections[1];
  a.cls = ElementClass::kRobot;
  a.track_id = 7;
  a.track_x_mm = 1000.5f;
  a.track_y_mm = 800.0f;
  a.field_x_mm = 990.0f;
  a.field_y_mm = 810.0f;
  a.vx_mm_s = 250.0f;
  a.vy_mm_s = -120.0f;
  a.track_age = 12;
  a.height_mm = 330.0f;
  Detection& b = r.detections[2];
  b.cls = ElementClass::kRobot;
  b.field_x_mm = 2000.0f;
  b.field_y_mm = 300.0f;
  r.count = 3;
  return r;
}

TEST(StationOutput, TheJsonHasEachRobotAtItsTracksPlaceAndThePeopleCount) {
  StationLines out;
  StationJsonSink sink(out, "robots.jsonl");
  const FrameResult r = sample_frame();
  PublishedFrame f;
  f.index = 4;
  f.result = &r;
  f.time_s = 1.5;
  ASSERT_TRUE(sink.frame(f));
  ASSERT_EQ(out.text.back(), '\n');
  const nlohmann::json j = nlohmann::json::parse(out.text);
  EXPECT_EQ(j["frame"], 4);
  EXPECT_EQ(j["device_timestamp"], 1234);
  EXPECT_EQ(j["people"], 2);
  ASSERT_EQ(j["robots"].size(), 2u);  // not the pawn
  EXPECT_EQ(j["robots"][0]["track_id"], 7);
  EXPECT_DOUBLE_EQ(j["robots"][0]["x_mm"].get<double>(), 1000.5);
  EXPECT_DOUBLE_EQ(j["robots"][0]["seen_x_mm"].get<double>(), 990.0);
  EXPECT_DOUBLE_EQ(j["robots"][0]["vy_mm_s"].get<double>(), -120.0);
  EXPECT_EQ(j["robots"][0]["track_age"], 12);
  EXPECT_EQ(j["robots"][1]["track_id"], 0);
  EXPECT_DOUBLE_EQ(j["robots"][1]["x_mm"].get<double>(), 2000.0);  // no track yet: where it was seen
  out.text.clear();
  ASSERT_TRUE(sink.unreadable(5, 99, "frame 5: short file"));
  EXPECT_EQ(nlohmann::json::parse(out.text)["error"], "frame 5: short file");
}

TEST(StationOutput, TheCsvHasItsHeaderOnceAndARowPerRobot) {
  StationLines out;
  StationCsvSink sink(out, "robots.csv");
  const FrameResult r = sample_frame();
  PublishedFrame f;
  f.result = &r;
  f.time_s = 0.25;
  ASSERT_TRUE(sink.frame(f));
  ASSERT_TRUE(sink.frame(f));
  EXPECT_EQ(out.text, std::string(StationCsvSink::kHeader) +
                          "1234,7,1000.5,800.0,250.0,-120.0,0.250\n1234,0,2000.0,300.0,0.0,0.0,0.250\n"
                          "1234,7,1000.5,800.0,250.0,-120.0,0.250\n1234,0,2000.0,300.0,0.0,0.0,0.250\n");
  FrameResult empty;
  f.result = &empty;
  StationLines none;
  StationCsvSink first_empty(none, "x.csv");
  ASSERT_TRUE(first_empty.frame(f));
  EXPECT_EQ(none.text, StationCsvSink::kHeader);  // the header even before the first robot
}

}  // namespace
}  // namespace kp
