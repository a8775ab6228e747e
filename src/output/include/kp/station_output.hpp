// The station mode's outputs: each frame's robots (tracked, field frame) as JSON Lines and as a CSV that a
// robot's own log can be compared with (docs/station.md).
#pragma once

#include <fmt/format.h>

#include <string>
#include <string_view>

#include "kp/line_output.hpp"
#include "kp/publisher.hpp"

namespace kp {

/// One JSON object per frame: {"frame", "device_timestamp", "time_s", "robots": [...], "people"}; each robot
/// with its track id, the track's x_mm, y_mm (the detection's where it has no track), vx_mm_s, vy_mm_s,
/// track_age, height_mm and the frame's own measured seen_x_mm, seen_y_mm.
class StationJsonSink : public FrameSink {
 public:
  StationJsonSink(LineSink& out, std::string name) : out_(out), name_(std::move(name)) {}
  bool frame(const PublishedFrame& f) override;
  bool unreadable(std::uint32_t index, std::uint32_t device_timestamp, std::string_view error) override;
  std::string_view target() const override { return name_; }

 private:
  LineSink& out_;
  std::string name_;
  fmt::memory_buffer line_;
};

/// The CSV: the header `device_timestamp,track_id,x_mm,y_mm,vx,vy,time_s`, then a row per robot per frame
/// (mm, mm/s, s; track_id 0: not tracked yet).
class StationCsvSink : public FrameSink {
 public:
  StationCsvSink(LineSink& out, std::string name) : out_(out), name_(std::move(name)) {}
  bool frame(const PublishedFrame& f) override;
  std::string_view target() const override { return name_; }
  static constexpr std::string_view kHeader = "device_timestamp,track_id,x_mm,y_mm,vx,vy,time_s\n";

 private:
  LineSink& out_;
  std::string name_;
  bool header_ = false;
  fmt::memory_buffer line_;
};

}  // namespace kp
