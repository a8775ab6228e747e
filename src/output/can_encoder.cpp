// CAN encoding of detections and status (protocol: include/kinect_perception_can.h), and its DBC text.
#include "kp/can_encoder.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace kp {

namespace {

// v clamped to [lo, hi] in double, then rounded: lround of a value beyond long's range (an infinity) is
// undefined (x86-64 gives LONG_MIN, so +inf would become the lower limit); NaN gives 0.
long saturate(double v, double lo, double hi) {
  if (!(v == v)) return 0;
  return std::lround(std::clamp(v, lo, hi));
}

}  // namespace

std::int16_t can_i16(double v) {
  return static_cast<std::int16_t>(saturate(v, -32768.0, 32767.0));
}
std::uint16_t can_u16(double v) {
  return static_cast<std::uint16_t>(saturate(v, 0.0, 65535.0));
}
std::uint8_t can_u8(double v) {
  return static_cast<std::uint8_t>(saturate(v, 0.0, 255.0));
}

CanEncoder::CanEncoder(const CanConfig& cfg)
    : base_(static_cast<std::uint32_t>(cfg.base_id) & 0x7FFu),
      max_det_(static_cast<std::size_t>(
          std::clamp(cfg.max_detections, 0, static_cast<int>(KP_CAN_MAX_DETECTIONS)))) {}

kp_can_enemy CanEncoder::enemy(const FrameResult& r) const {
  kp_can_enemy e{0, 0, 0xFFFFu, 0};
  float best = 1e30f;
  for (const Detection& d : r.view()) {
    if (d.cls != ElementClass::kRobot) continue;
    const float range = std::hypot(d.nearest_x_mm, d.nearest_y_mm);
    if (range >= best) continue;
    best = range;
    e.nearest_x_mm = can_i16(d.nearest_x_mm);
    e.nearest_y_mm = can_i16(d.nearest_y_mm);
    e.range_mm = std::min<std::uint16_t>(can_u16(range), 0xFFFEu);
    e.bearing_cdeg = can_i16(std::atan2(d.nearest_y_mm, d.nearest_x_mm) * 18000.0 / std::numbers::pi);
  }
  return e;
}

kp_can_enemy_track CanEncoder::enemy_track(const FrameResult& r) const {
  kp_can_enemy_track t{0, 0, 0, 0, 0};
  float best = 1e30f;
  for (const Detection& d : r.view()) {
    if (d.cls != ElementClass::kRobot || d.track_id == 0 || d.range_mm >= best) continue;
    best = d.range_mm;
    t.x_mm = can_i16(d.track_x_mm);
    t.y_mm = can_i16(d.track_y_mm);
    t.vx_mm_s = can_i16(d.vx_mm_s);  // (saturated to 12 bits by the header's encoder)
    t.vy_mm_s = can_i16(d.vy_mm_s);
    t.track_id = d.track_id;
  }
  return t;
}

std::size_t CanEncoder::encode_frame(const FrameResult& r, const CanFrameInfo& info,
                                     std::span<kp_can_frame> out) const {
  if (out.size() < kMaxCanFramesPerFrame) return 0;
  std::size_t n = 0;
  const kp_can_enemy e = enemy(r);
  kp_can_encode_enemy(&e, base_, &out[n++]);
  const kp_can_enemy_track et = enemy_track(r);
  kp_can_encode_enemy_track(&et, base_, &out[n++]);
  const std::size_t count = info.enabled ? std::min(r.count, max_det_) : 0;
  kp_can_frame_header h{};
  h.version = KP_CAN_PROTOCOL_VERSION;
  h.sequence = info.sequence;
  h.count = static_cast<std::uint8_t>(count);
  h.flags = static_cast<std::uint8_t>(
      (r.pose ? KP_CAN_FLAG_POSE : 0u) | (r.floor.fitted ? KP_CAN_FLAG_FLOOR : 0u) |
      (count < r.count ? KP_CAN_FLAG_TRUNCATED : 0u) | (info.blind ? KP_CAN_FLAG_BLIND : 0u) |
      (info.enabled ? KP_CAN_FLAG_ENABLED : 0u));
  h.latency_100us = info.latency_100us;
  h.capture_ms = info.capture_ms;
  kp_can_encode_frame_header(&h, base_, &out[n++]);
  const auto seq = static_cast<std::uint8_t>(info.sequence & 3u);
  for (std::size_t i = 0; i < count; ++i) {
    const Detection& d = r.detections[i];
    const auto idx = static_cast<std::uint8_t>(i);
    kp_can_det_pos p{};
    p.index = idx;
    p.sequence = seq;
    p.cls = static_cast<std::uint8_t>(d.cls);
    p.x_mm = can_i16(d.has_field ? d.field_x_mm : d.robot_x_mm);
    p.y_mm = can_i16(d.has_field ? d.field_y_mm : d.robot_y_mm);
    p.height_mm = can_u16(d.height_mm);
    kp_can_encode_det_pos(&p, base_, &out[n++]);
    kp_can_det_rel q{};
    q.index = idx;
    q.sequence = seq;
    q.range_mm = can_u16(d.range_mm);
    q.bearing_cdeg = can_i16(d.bearing_deg * 100.0);
    q.radius_mm = can_u8(d.radius_mm);
    q.fit_rms_quarter_mm = can_u8(d.fit_rms_mm * 4.0);
    q.pixels_64 = can_u8(d.pixels / 64.0);
    kp_can_encode_det_rel(&q, base_, &out[n++]);
    if (d.cls == ElementClass::kRobot) {
      kp_can_det_near m{};
      m.index = idx;
      m.sequence = seq;
      m.nearest_x_mm = can_i16(d.nearest_x_mm);
      m.nearest_y_mm = can_i16(d.nearest_y_mm);
      m.width_mm = can_u16(d.width_mm);
      kp_can_encode_det_near(&m, base_, &out[n++]);
    }
    if (d.cls == ElementClass::kRobot && d.track_id != 0) {
      const kp_can_det_track t{
          idx, seq, d.track_id, can_i16(d.vx_mm_s), can_i16(d.vy_mm_s), can_u8(d.track_age)};
      kp_can_encode_det_track(&t, base_, &out[n++]);
    }
  }
  return n;
}

kp_can_status status_message(const StatusInputs& in) {
  kp_can_status st{};
  st.flags = static_cast<std::uint8_t>(
      (in.enabled ? KP_CAN_FLAG_ENABLED : 0u) | (in.pose ? KP_CAN_FLAG_POSE : 0u) |
      (in.floor_fitted ? KP_CAN_FLAG_FLOOR : 0u) | (in.blind ? KP_CAN_FLAG_BLIND : 0u) |
      (in.accel ? KP_CAN_FLAG_ACCEL : 0u) | (in.bus_error ? KP_CAN_FLAG_BUS_ERROR : 0u));
  st.sensor = in.sensor;
  st.rate_half_hz = can_u8(2.0 * in.rate_hz);
  st.latency_100us = can_u16(in.latency_us / 100.0);
  st.dropped_frames = static_cast<std::uint8_t>(in.dropped_frames & 0xFFu);
  st.deadline_misses = static_cast<std::uint8_t>(in.deadline_misses & 0xFFu);
  st.can_errors = static_cast<std::uint8_t>(in.can_errors & 0xFFu);
  st.pitch_quarter_deg = static_cast<std::int8_t>(saturate(in.pitch_deg * 4.0, -128.0, 127.0));
  return st;
}

kp_can_match match_message(const MatchInputs& in) {
  kp_can_match m{};
  m.phase = in.phase > KP_CAN_MATCH_OVER ? static_cast<std::uint8_t>(KP_CAN_MATCH_OVER) : in.phase;
  m.cord_in = in.cord_in ? 1 : 0;
  m.colour = in.colour & 1u;
  m.match_time_100ms = can_u16(in.time_s * 10.0);
  m.match_length_s = can_u8(in.length_s);
  return m;
}

kp_can_frame CanEncoder::encode_match(const kp_can_match& m) const {
  kp_can_frame f;
  kp_can_encode_match(&m, base_, &f);
  return f;
}

kp_can_frame CanEncoder::encode_status(const kp_can_status& s) const {
  kp_can_frame f;
  kp_can_encode_status(&s, base_, &f);
  return f;
}

namespace {

struct SignalRow {
  std::uint32_t offset;
  int dlc;
  const char* message;
  const char* name;
  int start, length, is_signed;
  double factor, value_offset, min, max;
  const char* unit;
};

#define KP_ROW(msg, dlc, name, start, len, sgn, factor, off, mn, mx, unit) \
  {KP_CAN_##msg, dlc, #msg, #name, start, len, sgn, factor, off, mn, mx, unit},
constexpr SignalRow kRows[] = {KP_CAN_SIGNALS(KP_ROW)};
#undef KP_ROW

std::string number(double v) {
  return fmt::format("{}", v);
}

}  // namespace

std::string can_dbc_text(std::uint32_t base) {
  std::string s =
      "VERSION \"kinect-perception CAN protocol 2\"\n\nNS_ :\n\tCM_\n\tBA_DEF_\n\tBA_\n\tVAL_\n\nBS_:\n\n"
      "BU_: PERCEPTION MOTION_CONTROLLER\n";
  const char* prev = "";
  for (const SignalRow& r : kRows) {
    if (std::string(prev) != r.message) {
      const bool in = r.offset == KP_CAN_COMMAND || r.offset == KP_CAN_POSE;
      s += fmt::format("\nBO_ {} KP_{}: {} {}\n", base + r.offset, r.message, r.dlc,
                       in ? "MOTION_CONTROLLER" : "PERCEPTION");
      prev = r.message;
    }
    const bool in = r.offset == KP_CAN_COMMAND || r.offset == KP_CAN_POSE;
    s += fmt::format(" SG_ {} : {}|{}@1{} ({},{}) [{}|{}] \"{}\" {}\n", r.name, r.start, r.length,
                     r.is_signed ? "-" : "+", number(r.factor), number(r.value_offset), number(r.min),
                     number(r.max), r.unit, in ? "PERCEPTION" : "MOTION_CONTROLLER");
  }
  s += "\nBA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 65535;\nBA_DEF_DEF_ \"GenMsgCycleTime\" 0;\n";
  s += fmt::format(
      "BA_ \"GenMsgCycleTime\" BO_ {} 33;\nBA_ \"GenMsgCycleTime\" BO_ {} 33;\nBA_ \"GenMsgCycleTime\" BO_ "
      "{} "
      "33;\n",
      base + KP_CAN_MATCH, base + KP_CAN_STATUS, base + KP_CAN_ENEMY);
  s += fmt::format(
      "\nVAL_ {} class 0 \"pawn\" 1 \"two_pawns\" 2 \"king\" 3 \"king_on_pawn\" 4 \"king_on_two_pawns\" "
      "5 \"robot\" ;\n",
      base + KP_CAN_DET_POS);
  s += fmt::format("VAL_ {} command 0 \"disable\" 1 \"enable\" 2 \"reset_counters\" 3 \"identify\" ;\n",
                   base + KP_CAN_COMMAND);
  s += fmt::format("VAL_ {} phase 0 \"waiting\" 1 \"running\" 2 \"over\" ;\n", base + KP_CAN_MATCH);
  s += fmt::format("VAL_ {} colour 0 \"red\" 1 \"blue\" ;\n", base + KP_CAN_MATCH);
  s += fmt::format("VAL_ {} sensor 0 \"ok\" 1 \"none\" 2 \"stalled\" 3 \"end_of_dump\" 4 \"stopped\" ;\n",
                   base + KP_CAN_STATUS);
  return s;
}

}  // namespace kp
