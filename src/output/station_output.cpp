// The station's JSON Lines and CSV: every robot detection of a frame, at its track's filtered place.
#include "kp/station_output.hpp"

#include <cmath>
#include <iterator>

#include "kp/json_output.hpp"

namespace kp {

namespace {

// A robot's reported place: its track's filtered centre, or the measured one before it has a track (mm).
float place_x(const Detection& d) {
  return d.track_id ? d.track_x_mm : d.field_x_mm;
}
float place_y(const Detection& d) {
  return d.track_id ? d.track_y_mm : d.field_y_mm;
}

// A finite number, or 0 (a NaN would make the line invalid).
double fin(double v) {
  return std::isfinite(v) ? v : 0.0;
}

}  // namespace

bool StationJsonSink::frame(const PublishedFrame& f) {
  const FrameResult& r = *f.result;
  line_.clear();
  auto it = std::back_inserter(line_);
  fmt::format_to(it, "{{\"frame\": {}, \"device_timestamp\": {}, \"time_s\": {:.3f}, \"robots\": [", f.index,
                 r.device_timestamp, fin(f.time_s));
  bool first = true;
  for (const Detection& d : r.view()) {
    if (d.cls != ElementClass::kRobot) continue;
    fmt::format_to(it,
                   "{}{{\"track_id\": {}, \"x_mm\": {:.1f}, \"y_mm\": {:.1f}, \"vx_mm_s\": {:.1f}, "
                   "\"vy_mm_s\": {:.1f}, \"track_age\": {}, \"height_mm\": {:.1f}, \"seen_x_mm\": {:.1f}, "
                   "\"seen_y_mm\": {:.1f}}}",
                   first ? "" : ", ", d.track_id, fin(place_x(d)), fin(place_y(d)), fin(d.vx_mm_s),
                   fin(d.vy_mm_s), d.track_age, fin(d.height_mm), fin(d.field_x_mm), fin(d.field_y_mm));
    first = false;
  }
  fmt::format_to(it, "], \"people\": {}}}\n", r.classify.people);
  return out_.line({line_.data(), line_.size()});
}

bool StationJsonSink::unreadable(std::uint32_t index, std::uint32_t device_timestamp,
                                 std::string_view error) {
  line_.clear();
  append_error_json(line_, index, device_timestamp, error);
  line_.push_back('\n');
  return out_.line({line_.data(), line_.size()});
}

bool StationCsvSink::frame(const PublishedFrame& f) {
  line_.clear();
  if (!header_) line_.append(kHeader);
  header_ = true;
  auto it = std::back_inserter(line_);
  const FrameResult& r = *f.result;
  for (const Detection& d : r.view())
    if (d.cls == ElementClass::kRobot)
      fmt::format_to(it, "{},{},{:.1f},{:.1f},{:.1f},{:.1f},{:.3f}\n", r.device_timestamp, d.track_id,
                     fin(place_x(d)), fin(place_y(d)), fin(d.vx_mm_s), fin(d.vy_mm_s), fin(f.time_s));
  return line_.size() == 0 || out_.line({line_.data(), line_.size()});
}

}  // namespace kp
