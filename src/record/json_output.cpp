// JSON Lines writer into a reused buffer (no allocation once the buffer has grown).
#include "kp/json_output.hpp"

#include <cmath>
#include <iterator>

namespace kp {

namespace {

// A float field of the JSON: written with the field's format spec, or as null when it is NaN or infinite
// (JSON has no such numbers).
struct JsonNumber {
  double v;
};
JsonNumber jn(double v) {
  return {v};
}

}  // namespace
}  // namespace kp

template <>
struct fmt::formatter<kp::JsonNumber> : fmt::formatter<double> {
  auto format(const kp::JsonNumber& n, format_context& ctx) const {
    if (!std::isfinite(n.v)) return fmt::format_to(ctx.out(), "null");
    return fmt::formatter<double>::format(n.v, ctx);
  }
};

namespace kp {

namespace {
void append_escaped(fmt::memory_buffer& out, std::string_view s) {
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out.push_back('\\');
      out.push_back(c);
    } else if (static_cast<unsigned char>(c) < 0x20) {
      fmt::format_to(std::back_inserter(out), "\\u{:04x}", static_cast<unsigned>(c));
    } else {
      out.push_back(c);
    }
  }
}
}  // namespace

void append_frame_json(fmt::memory_buffer& out, std::uint32_t frame_index, const FrameResult& r) {
  auto it = std::back_inserter(out);
  fmt::format_to(it, "{{\"frame\": {}, \"device_timestamp\": {}, \"detections\": [", frame_index,
                 r.device_timestamp);
  for (std::size_t i = 0; i < r.count; ++i) {
    const Detection& d = r.detections[i];
    fmt::format_to(it, "{}{{\"class\": \"{}\"", i ? ", " : "", class_name(d.cls));
    if (d.has_field)
      fmt::format_to(it, ", \"x_mm\": {:.1f}, \"y_mm\": {:.1f}", jn(d.field_x_mm), jn(d.field_y_mm));
    fmt::format_to(
        it,
        ", \"robot_x_mm\": {:.1f}, \"robot_y_mm\": {:.1f}, \"height_mm\": {:.1f}, \"radius_mm\": {:.1f}, "
        "\"pixels\": {}, \"range_mm\": {:.1f}, \"bearing_deg\": {:.2f}, \"fit_rms_mm\": {:.2f}, "
        "\"fit_points\": {}",
        jn(d.robot_x_mm), jn(d.robot_y_mm), jn(d.height_mm), jn(d.radius_mm), d.pixels, jn(d.range_mm),
        jn(d.bearing_deg), jn(d.fit_rms_mm), d.fit_points);
    if (d.cls == ElementClass::kRobot)
      fmt::format_to(it, ", \"nearest_x_mm\": {:.1f}, \"nearest_y_mm\": {:.1f}", jn(d.nearest_x_mm),
                     jn(d.nearest_y_mm));
    if (d.track_id != 0)
      fmt::format_to(it, ", \"track_id\": {}, \"vx_mm_s\": {:.1f}, \"vy_mm_s\": {:.1f}, \"track_age\": {}",
                     d.track_id, jn(d.vx_mm_s), jn(d.vy_mm_s), d.track_age);
    out.push_back('}');
  }
  fmt::format_to(it,
                 "], \"floor\": {{\"fitted\": {}, \"points\": {}, \"rms_mm\": {:.2f}, \"a\": {:.5f}, "
                 "\"b\": {:.5f}, \"c_mm\": {:.1f}",
                 r.floor.fitted ? "true" : "false", r.floor.points, jn(r.floor.rms_mm), jn(r.floor.a),
                 jn(r.floor.b), jn(r.floor.c_mm));
  if (!r.floor.fitted) {
    out.append(std::string_view(", \"fallback\": \""));
    append_escaped(out, fallback_text(r.floor.fallback));
    out.push_back('"');
  }
  const AttitudeEstimate& at = r.attitude;
  fmt::format_to(
      it,
      "}}, \"attitude\": {{\"pitch_deg\": {:.2f}, \"roll_deg\": {:.2f}, \"source\": \"{}\", "
      "\"fused_pitch_deg\": {:.2f}, \"fused_roll_deg\": {:.2f}, \"floor_used\": {}, \"refits\": {}, "
      "\"accel\": \"{}\"",
      jn(at.aimed.pitch_deg), jn(at.aimed.roll_deg), attitude_source_text(at.source), jn(at.fused.pitch_deg),
      jn(at.fused.roll_deg), at.floor_used ? "true" : "false", at.refits, accel_use_text(at.accel_use));
  if (at.accel_use == AccelUse::kUsed || at.accel_use == AccelUse::kRejected)
    fmt::format_to(it, ", \"accel_pitch_deg\": {:.2f}, \"accel_roll_deg\": {:.2f}", jn(at.accel.pitch_deg),
                   jn(at.accel.roll_deg));
  out.append(std::string_view("}, \"walls\": ["));
  bool first = true;
  for (int b = 0; b < kBorders; ++b) {
    const WallEstimate& w = r.filter.walls[b];
    if (!w.found) continue;
    fmt::format_to(it, "{}{{\"border\": \"{}\", \"offset_mm\": {:.1f}, \"points\": {}}}", first ? "" : ", ",
                   kBorderNames[b], jn(w.offset_mm), w.points);
    first = false;
  }
  fmt::format_to(
      it,
      "], \"mask_pixels\": {}, \"clusters\": {}, \"dismissed_small\": {}, \"rejected\": {}, "
      "\"timing_us\": {{\"floor\": {}, \"filter\": {}, \"label\": {}, \"classify\": {}, \"total\": {}}}}}",
      r.filter.kept, r.classify.clusters, r.classify.too_small, r.classify.rejected, r.timing.floor_us,
      r.timing.filter_us, r.timing.label_us, r.timing.classify_us, r.timing.total_us);
}

void append_verdicts_json(fmt::memory_buffer& out, std::span<const ClusterVerdict> verdicts) {
  auto it = std::back_inserter(out);
  out.append(std::string_view(", \"clusters_debug\": ["));
  for (std::size_t i = 0; i < verdicts.size(); ++i) {
    const ClusterVerdict& v = verdicts[i];
    fmt::format_to(
        it,
        "{}{{\"verdict\": \"{}\", \"robot\": {}, \"person\": {}, \"robot_x_mm\": {:.1f}, \"robot_y_mm\": "
        "{:.1f}, "
        "\"height_mm\": {:.1f}, \"min_height_mm\": {:.1f}, \"extent_x_mm\": {:.1f}, \"extent_y_mm\": {:.1f}, "
        "\"pixels\": {}, \"fit_points\": {}, \"radius_mm\": {:.1f}, "
        "\"rms_mm\": {:.2f}, \"max_rms_mm\": {:.2f}, \"faces_rms_mm\": {:.2f}, \"cut\": \"{}\", "
        "\"upper_slice\": {}, \"touching\": {}}}",
        i ? ", " : "", verdict_name(v.verdict), v.robot ? "true" : "false", v.person ? "true" : "false",
        jn(v.x_mm), jn(v.y_mm), jn(v.max_h_mm), jn(v.min_h_mm), jn(v.extent_x_mm), jn(v.extent_y_mm),
        v.pixels, v.fit_points, jn(v.radius_mm), jn(v.rms_mm), jn(v.max_rms_mm), jn(v.faces_rms_mm),
        cut_name(v.cut), v.upper_slice ? "true" : "false", v.touching ? "true" : "false");
  }
  out.push_back(']');
}

void append_error_json(fmt::memory_buffer& out, std::uint32_t frame_index, std::uint32_t device_timestamp,
                       std::string_view error) {
  fmt::format_to(std::back_inserter(out),
                 "{{\"frame\": {}, \"device_timestamp\": {}, \"detections\": [], \"error\": \"", frame_index,
                 device_timestamp);
  append_escaped(out, error);
  out.append(std::string_view("\"}"));
}

}  // namespace kp
