// Unit tests of the CAN protocol: round trips, limits and rounding, malformed frames, the signal table
// against the encoders, the DBC file against the table, the candump log format.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "kinect_perception_can.h"
#include "kp/can_encoder.hpp"
#include "kp/can_input.hpp"
#include "kp/can_log.hpp"
#include "kp/can_transport.hpp"

namespace kp {
namespace {

constexpr std::uint32_t kBase = KP_CAN_DEFAULT_BASE_ID;

// A signal's raw value read the way a DBC reader does (Intel byte order).
std::int64_t extract(const kp_can_frame& f, int start, int length, bool is_signed) {
  std::uint64_t all = 0;
  for (int i = 0; i < 8; ++i) all |= static_cast<std::uint64_t>(f.data[i]) << (8 * i);
  std::uint64_t v = (all >> start) & ((length == 64) ? ~0ull : ((1ull << length) - 1));
  if (is_signed && (v >> (length - 1)) & 1u) return static_cast<std::int64_t>(v) - (1ll << length);
  return static_cast<std::int64_t>(v);
}

struct Row {
  std::uint32_t offset;
  int dlc;
  const char* message;
  const char* name;
  int start, length, is_signed;
};
#define KP_TEST_ROW(msg, dlc, name, start, len, sgn, factor, off, mn, mx, unit) \
  {KP_CAN_##msg, dlc, #msg, #name, start, len, sgn},
const Row kTable[] = {KP_CAN_SIGNALS(KP_TEST_ROW)};
#undef KP_TEST_ROW

std::int64_t signal(const kp_can_frame& f, const char* message, const char* name) {
  for (const Row& r : kTable) {
    if (std::string(r.message) == message && std::string(r.name) == name) {
      EXPECT_EQ(f.id, kBase + r.offset) << message;
      EXPECT_EQ(f.dlc, r.dlc) << message;
      return extract(f, r.start, r.length, r.is_signed != 0);
    }
  }
  ADD_FAILURE() << "no signal " << message << "." << name;
  return 0;
}

TEST(CanProtocol, EveryMessageRoundTripsAndMatchesTheSignalTable) {
  kp_can_frame f;
  const kp_can_command c{KP_CAN_CMD_IDENTIFY, 5};
  kp_can_encode_command(&c, kBase, &f);
  EXPECT_EQ(signal(f, "COMMAND", "command"), 3);
  EXPECT_EQ(signal(f, "COMMAND", "argument"), 5);
  kp_can_command c2{};
  EXPECT_EQ(kp_can_decode_command(&f, kBase, &c2), KP_CAN_OK);
  EXPECT_EQ(c2.argument, 5);

  const kp_can_pose p{-1234, 2100, -31416, 60000};
  kp_can_encode_pose(&p, kBase, &f);
  EXPECT_EQ(signal(f, "POSE", "x"), -1234);
  EXPECT_EQ(signal(f, "POSE", "y"), 2100);
  EXPECT_EQ(signal(f, "POSE", "heading"), -31416);
  EXPECT_EQ(signal(f, "POSE", "mc_time"), 60000);
  kp_can_pose p2{};
  EXPECT_EQ(kp_can_decode_pose(&f, kBase, &p2), KP_CAN_OK);
  EXPECT_EQ(p2.heading_e4rad, -31416);

  const kp_can_status s{0x35, KP_CAN_SENSOR_STALLED, 59, 1234, 200, 7, 9, -58};
  kp_can_encode_status(&s, kBase, &f);
  EXPECT_EQ(signal(f, "STATUS", "flags"), 0x35);
  EXPECT_EQ(signal(f, "STATUS", "sensor"), 2);
  EXPECT_EQ(signal(f, "STATUS", "rate"), 59);
  EXPECT_EQ(signal(f, "STATUS", "latency"), 1234);
  EXPECT_EQ(signal(f, "STATUS", "dropped_frames"), 200);
  EXPECT_EQ(signal(f, "STATUS", "deadline_misses"), 7);
  EXPECT_EQ(signal(f, "STATUS", "can_errors"), 9);
  EXPECT_EQ(signal(f, "STATUS", "pitch"), -58);
  kp_can_status s2{};
  EXPECT_EQ(kp_can_decode_status(&f, kBase, &s2), KP_CAN_OK);
  EXPECT_EQ(s2.latency_100us, 1234);
  EXPECT_EQ(s2.rate_half_hz, 59);

  const kp_can_enemy e{800, -300, 854, -2056};
  kp_can_encode_enemy(&e, kBase, &f);
  EXPECT_EQ(signal(f, "ENEMY", "nearest_x"), 800);
  EXPECT_EQ(signal(f, "ENEMY", "nearest_y"), -300);
  EXPECT_EQ(signal(f, "ENEMY", "range"), 854);
  EXPECT_EQ(signal(f, "ENEMY", "bearing"), -2056);

  const kp_can_frame_header h{KP_CAN_PROTOCOL_VERSION, 201, 12, KP_CAN_FLAG_POSE, 15, 40000};
  kp_can_encode_frame_header(&h, kBase, &f);
  EXPECT_EQ(signal(f, "FRAME", "version"), KP_CAN_PROTOCOL_VERSION);
  EXPECT_EQ(signal(f, "FRAME", "sequence"), 201);
  EXPECT_EQ(signal(f, "FRAME", "count"), 12);
  EXPECT_EQ(signal(f, "FRAME", "flags"), 1);
  EXPECT_EQ(signal(f, "FRAME", "latency"), 15);
  EXPECT_EQ(signal(f, "FRAME", "capture_time"), 40000);

  const kp_can_det_pos d{61, 2, KP_CAN_CLASS_KING_ON_PAWN, 2999, -5, 301};
  kp_can_encode_det_pos(&d, kBase, &f);
  EXPECT_EQ(signal(f, "DET_POS", "index"), 61);
  EXPECT_EQ(signal(f, "DET_POS", "sequence"), 2);
  EXPECT_EQ(signal(f, "DET_POS", "class"), 3);
  EXPECT_EQ(signal(f, "DET_POS", "x"), 2999);
  EXPECT_EQ(signal(f, "DET_POS", "y"), -5);
  EXPECT_EQ(signal(f, "DET_POS", "height"), 301);

  const kp_can_det_rel r{4, 1, 2750, -1799, 101, 37, 88};
  kp_can_encode_det_rel(&r, kBase, &f);
  EXPECT_EQ(signal(f, "DET_REL", "index"), 4);
  EXPECT_EQ(signal(f, "DET_REL", "range"), 2750);
  EXPECT_EQ(signal(f, "DET_REL", "bearing"), -1799);
  EXPECT_EQ(signal(f, "DET_REL", "radius"), 101);
  EXPECT_EQ(signal(f, "DET_REL", "fit_rms"), 37);
  EXPECT_EQ(signal(f, "DET_REL", "pixels"), 88);
  kp_can_det_rel r2{};
  EXPECT_EQ(kp_can_decode_det_rel(&f, kBase, &r2), KP_CAN_OK);
  EXPECT_EQ(r2.bearing_cdeg, -1799);

  const kp_can_det_near n{9, 0, 1500, -400, 320};
  kp_can_encode_det_near(&n, kBase, &f);
  EXPECT_EQ(signal(f, "DET_NEAR", "nearest_x"), 1500);
  EXPECT_EQ(signal(f, "DET_NEAR", "nearest_y"), -400);
  EXPECT_EQ(signal(f, "DET_NEAR", "width"), 320);

  // version 2: the tracks; ENEMY_TRACK's velocities are 12-bit signed, every value round trips
  for (const std::int16_t v : {-2048, -1, 0, 1, 777, 2047}) {
    const kp_can_enemy_track t{-1200, 2999, v, static_cast<std::int16_t>(-v - 1), 200};
    kp_can_encode_enemy_track(&t, kBase, &f);
    EXPECT_EQ(signal(f, "ENEMY_TRACK", "x"), -1200);
    EXPECT_EQ(signal(f, "ENEMY_TRACK", "y"), 2999);
    EXPECT_EQ(signal(f, "ENEMY_TRACK", "vx"), v);
    EXPECT_EQ(signal(f, "ENEMY_TRACK", "vy"), -v - 1);
    EXPECT_EQ(signal(f, "ENEMY_TRACK", "track_id"), 200);
    kp_can_enemy_track t2{};
    ASSERT_EQ(kp_can_decode_enemy_track(&f, kBase, &t2), KP_CAN_OK);
    EXPECT_EQ(t2.vx_mm_s, v);
    EXPECT_EQ(t2.vy_mm_s, -v - 1);
  }
  const kp_can_det_track k{62, 3, 17, -1500, 32000, 45};
  kp_can_encode_det_track(&k, kBase, &f);
  EXPECT_EQ(signal(f, "DET_TRACK", "index"), 62);
  EXPECT_EQ(signal(f, "DET_TRACK", "sequence"), 3);
  EXPECT_EQ(signal(f, "DET_TRACK", "track_id"), 17);
  EXPECT_EQ(signal(f, "DET_TRACK", "vx"), -1500);
  EXPECT_EQ(signal(f, "DET_TRACK", "vy"), 32000);
  EXPECT_EQ(signal(f, "DET_TRACK", "track_age"), 45);
  kp_can_det_track k2{};
  EXPECT_EQ(kp_can_decode_det_track(&f, kBase, &k2), KP_CAN_OK);
  EXPECT_EQ(k2.vy_mm_s, 32000);
}

TEST(CanProtocol, MalformedFramesAreRejected) {
  kp_can_frame f;
  const kp_can_pose p{0, 0, 0, 0};
  kp_can_encode_pose(&p, kBase, &f);
  kp_can_pose out{};
  kp_can_frame g = f;
  g.dlc = 7;
  EXPECT_EQ(kp_can_decode_pose(&g, kBase, &out), KP_CAN_ERR_DLC);
  g = f;
  g.id += 1;
  EXPECT_EQ(kp_can_decode_pose(&g, kBase, &out), KP_CAN_ERR_ID);
  g = f;
  kp_can_put16(g.data + 4, 31417);  // heading beyond pi
  EXPECT_EQ(kp_can_decode_pose(&g, kBase, &out), KP_CAN_ERR_VALUE);
  EXPECT_EQ(kp_can_decode_pose(&f, kBase + 0x40, &out), KP_CAN_ERR_ID);  // another base id

  kp_can_frame_header h{KP_CAN_PROTOCOL_VERSION, 0, 3, 0, 0, 0};
  kp_can_encode_frame_header(&h, kBase, &f);
  f.data[0] = 3;  // a version this header does not know
  kp_can_frame_header h2{};
  EXPECT_EQ(kp_can_decode_frame_header(&f, kBase, &h2), KP_CAN_ERR_VERSION);
  f.data[0] = 0;
  EXPECT_EQ(kp_can_decode_frame_header(&f, kBase, &h2), KP_CAN_ERR_VERSION);
  f.data[0] = 1;  // version 1 frames stay decodable
  EXPECT_EQ(kp_can_decode_frame_header(&f, kBase, &h2), KP_CAN_OK);
  EXPECT_EQ(h2.version, 1);
  EXPECT_EQ(h2.count, 3);
  kp_can_status st{};
  st.sensor = KP_CAN_SENSOR_STOPPED;  // version 2's new state
  kp_can_encode_status(&st, kBase, &f);
  kp_can_status st2{};
  EXPECT_EQ(kp_can_decode_status(&f, kBase, &st2), KP_CAN_OK);
  EXPECT_EQ(st2.sensor, KP_CAN_SENSOR_STOPPED);
  f.data[1] = static_cast<std::uint8_t>((f.data[1] & 0xF0u) | 5u);
  EXPECT_EQ(kp_can_decode_status(&f, kBase, &st2), KP_CAN_ERR_VALUE);
  const kp_can_det_pos d{1, 0, KP_CAN_CLASS_PAWN, 0, 0, 50};
  kp_can_encode_det_pos(&d, kBase, &f);
  f.data[1] = 6;  // no such class
  kp_can_det_pos d2{};
  EXPECT_EQ(kp_can_decode_det_pos(&f, kBase, &d2), KP_CAN_ERR_VALUE);
  f.data[1] = 0;
  f.data[0] = 63;  // index 63 means none
  EXPECT_EQ(kp_can_decode_det_pos(&f, kBase, &d2), KP_CAN_ERR_VALUE);
  kp_can_command c{9, 0};
  kp_can_encode_command(&c, kBase, &f);
  kp_can_command c2{};
  EXPECT_EQ(kp_can_decode_command(&f, kBase, &c2), KP_CAN_ERR_VALUE);
  const kp_can_det_track k{1, 0, 0, 0, 0, 0};  // track id 0 is no track
  kp_can_encode_det_track(&k, kBase, &f);
  kp_can_det_track k2{};
  EXPECT_EQ(kp_can_decode_det_track(&f, kBase, &k2), KP_CAN_ERR_VALUE);
  f.data[1] = 4;
  f.dlc = 8;
  EXPECT_EQ(kp_can_decode_det_track(&f, kBase, &k2), KP_CAN_ERR_DLC);
  const kp_can_enemy_track et{0, 0, 0, 0, 0};  // none tracked: a valid message
  kp_can_encode_enemy_track(&et, kBase, &f);
  kp_can_enemy_track et2{};
  EXPECT_EQ(kp_can_decode_enemy_track(&f, kBase, &et2), KP_CAN_OK);
}

TEST(CanProtocol, LimitsAndRounding) {
  EXPECT_EQ(can_i16(1.5), 2);
  EXPECT_EQ(can_i16(-1.5), -2);
  EXPECT_EQ(can_i16(40000.0), 32767);
  EXPECT_EQ(can_i16(-40000.0), -32768);
  EXPECT_EQ(can_i16(NAN), 0);
  EXPECT_EQ(can_u16(-3.0), 0);
  EXPECT_EQ(can_u16(70000.0), 65535);
  EXPECT_EQ(can_u8(255.4), 255);
  EXPECT_EQ(can_u8(300.0), 255);
  // infinities and values beyond long's range saturate at the limit on their side (lround alone would give
  // LONG_MIN on x86-64)
  EXPECT_EQ(can_i16(INFINITY), 32767);
  EXPECT_EQ(can_i16(-INFINITY), -32768);
  EXPECT_EQ(can_i16(1e300), 32767);
  EXPECT_EQ(can_u16(INFINITY), 65535);
  EXPECT_EQ(can_u16(-INFINITY), 0);
  EXPECT_EQ(can_u8(1e30), 255);
  EXPECT_EQ(can_u8(NAN), 0);
  kp_can_status s{};
  s.latency_100us = 9999;  // saturates at the 12-bit field's 409.5 ms
  kp_can_frame f;
  kp_can_encode_status(&s, kBase, &f);
  kp_can_status s2{};
  ASSERT_EQ(kp_can_decode_status(&f, kBase, &s2), KP_CAN_OK);
  EXPECT_EQ(s2.latency_100us, 4095);
}

FrameResult result_with(std::initializer_list<Detection> dets, bool pose) {
  FrameResult r;
  for (const Detection& d : dets) r.detections[r.count++] = d;
  if (pose) r.pose = Pose2D{1500, 150, 1.5707963f};
  r.floor.fitted = true;
  return r;
}

TEST(CanEncoder, FramesInPriorityOrderWithEnemyAndTruncation) {
  Detection pawn;
  pawn.cls = ElementClass::kPawn;
  pawn.has_field = true;
  pawn.field_x_mm = 1540.4f;
  pawn.field_y_mm = 1049.6f;
  pawn.robot_x_mm = 899.6f;
  pawn.height_mm = 50.6f;
  pawn.radius_mm = 99.6f;
  pawn.range_mm = 900.2f;
  pawn.bearing_deg = -2.546f;
  pawn.fit_rms_mm = 0.78f;
  pawn.pixels = 5305;
  Detection robot = pawn;
  robot.cls = ElementClass::kRobot;
  robot.nearest_x_mm = 1400.0f;
  robot.nearest_y_mm = -500.0f;
  robot.width_mm = 330.0f;
  robot.track_id = 7;
  robot.track_x_mm = 2100.4f;
  robot.track_y_mm = 480.6f;
  robot.vx_mm_s = -2500.0f;  // beyond ENEMY_TRACK's 12 bits: saturated there, not in DET_TRACK
  robot.vy_mm_s = 310.4f;
  robot.track_age = 300;
  const FrameResult r = result_with({pawn, robot, pawn}, true);
  CanConfig cc;
  cc.max_detections = 2;
  const CanEncoder enc(cc);
  std::vector<kp_can_frame> out(kMaxCanFramesPerFrame);
  CanFrameInfo info;
  info.sequence = 6;
  const std::size_t n = enc.encode_frame(r, info, out);
  // ENEMY, ENEMY_TRACK, FRAME, pawn (2), robot (4: with DET_NEAR and DET_TRACK); the third is cut
  ASSERT_EQ(n, 3u + 2u + 4u);
  EXPECT_EQ(out[0].id, kBase + KP_CAN_ENEMY);
  EXPECT_EQ(out[1].id, kBase + KP_CAN_ENEMY_TRACK);
  EXPECT_EQ(out[2].id, kBase + KP_CAN_FRAME);
  kp_can_frame_header h{};
  ASSERT_EQ(kp_can_decode_frame_header(&out[2], kBase, &h), KP_CAN_OK);
  EXPECT_EQ(h.count, 2);
  EXPECT_EQ(h.flags, KP_CAN_FLAG_POSE | KP_CAN_FLAG_FLOOR | KP_CAN_FLAG_TRUNCATED | KP_CAN_FLAG_ENABLED);
  kp_can_det_pos d{};
  ASSERT_EQ(kp_can_decode_det_pos(&out[3], kBase, &d), KP_CAN_OK);
  EXPECT_EQ(d.sequence, 2);  // 6 mod 4
  EXPECT_EQ(d.x_mm, 1540);
  EXPECT_EQ(d.y_mm, 1050);
  EXPECT_EQ(d.height_mm, 51);
  kp_can_det_rel q{};
  ASSERT_EQ(kp_can_decode_det_rel(&out[4], kBase, &q), KP_CAN_OK);
  EXPECT_EQ(q.bearing_cdeg, -255);
  EXPECT_EQ(q.radius_mm, 100);
  EXPECT_EQ(q.fit_rms_quarter_mm, 3);
  EXPECT_EQ(q.pixels_64, 83);
  kp_can_det_near m{};
  ASSERT_EQ(kp_can_decode_det_near(&out[7], kBase, &m), KP_CAN_OK);
  EXPECT_EQ(m.index, 1);
  EXPECT_EQ(m.width_mm, 330);
  kp_can_det_track t{};
  ASSERT_EQ(kp_can_decode_det_track(&out[8], kBase, &t), KP_CAN_OK);
  EXPECT_EQ(t.index, 1);
  EXPECT_EQ(t.sequence, 2);
  EXPECT_EQ(t.track_id, 7);
  EXPECT_EQ(t.vx_mm_s, -2500);
  EXPECT_EQ(t.vy_mm_s, 310);
  EXPECT_EQ(t.track_age, 255);  // saturated
  kp_can_enemy_track et{};
  ASSERT_EQ(kp_can_decode_enemy_track(&out[1], kBase, &et), KP_CAN_OK);
  EXPECT_EQ(et.x_mm, 2100);
  EXPECT_EQ(et.y_mm, 481);
  EXPECT_EQ(et.vx_mm_s, -2048);
  EXPECT_EQ(et.vy_mm_s, 310);
  EXPECT_EQ(et.track_id, 7);
  EXPECT_EQ(signal(out[1], "ENEMY_TRACK", "vx"), -2048);  // the DBC reads the same
  EXPECT_EQ(signal(out[1], "ENEMY_TRACK", "vy"), 310);
  kp_can_enemy e{};
  ASSERT_EQ(kp_can_decode_enemy(&out[0], kBase, &e), KP_CAN_OK);
  EXPECT_EQ(e.nearest_x_mm, 1400);
  EXPECT_EQ(e.range_mm, static_cast<std::uint16_t>(std::lround(std::hypot(1400.0, 500.0))));
  EXPECT_EQ(e.bearing_cdeg,
            static_cast<std::int16_t>(std::lround(std::atan2(-500.0, 1400.0) * 18000.0 / M_PI)));
}

TEST(CanEncoder, NoEnemyNoPoseAndDisabled) {
  Detection pawn;
  pawn.robot_x_mm = 700.0f;
  pawn.robot_y_mm = -20.0f;
  const FrameResult r = result_with({pawn}, false);
  const CanEncoder enc{CanConfig{}};
  std::vector<kp_can_frame> out(kMaxCanFramesPerFrame);
  ASSERT_EQ(enc.encode_frame(r, CanFrameInfo{}, out), 5u);
  kp_can_enemy e{};
  ASSERT_EQ(kp_can_decode_enemy(&out[0], kBase, &e), KP_CAN_OK);
  EXPECT_EQ(e.range_mm, 0xFFFF);
  kp_can_enemy_track et{};
  ASSERT_EQ(kp_can_decode_enemy_track(&out[1], kBase, &et), KP_CAN_OK);
  EXPECT_EQ(et.track_id, 0);  // no tracked robot
  kp_can_det_pos d{};
  ASSERT_EQ(kp_can_decode_det_pos(&out[3], kBase, &d), KP_CAN_OK);
  EXPECT_EQ(d.x_mm, 700);  // robot frame without a pose
  CanFrameInfo off;
  off.enabled = false;
  EXPECT_EQ(enc.encode_frame(r, off, out), 3u);
}

// The version 1 DBC, kept as released: every message and signal line of it is in the current DBC unchanged,
// so a motion controller built on version 1 still decodes what it knows.
TEST(CanDbc, EveryVersion1MessageKeepsItsLayout) {
  std::ifstream v1(std::string(KP_SOURCE_DIR) + "/include/kinect_perception_can_v1.dbc");
  ASSERT_TRUE(v1);
  const std::string now = can_dbc_text();
  int lines = 0;
  for (std::string line; std::getline(v1, line);) {
    if (line.rfind("BO_ ", 0) != 0 && line.rfind(" SG_ ", 0) != 0) continue;
    EXPECT_NE(now.find(line + "\n"), std::string::npos) << line;
    ++lines;
  }
  EXPECT_EQ(lines, 8 + 42);  // version 1's eight messages and their signals
}

TEST(CanDbc, TheFileIsGeneratedFromTheHeader) {
  std::ifstream in(std::string(KP_SOURCE_DIR) + "/include/kinect_perception_can.dbc");
  ASSERT_TRUE(in);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), can_dbc_text())
      << "regenerate with: kinect-perception can-dbc > include/kinect_perception_can.dbc";
  // every signal of the table appears with its layout
  for (const Row& r : kTable) {
    const std::string sg = std::string(" SG_ ") + r.name + " : " + std::to_string(r.start) + "|" +
                           std::to_string(r.length) + "@1" + (r.is_signed ? "-" : "+");
    EXPECT_NE(ss.str().find(sg), std::string::npos) << sg;
  }
}

// Lines into a string.
struct StringLines : LineSink {
  std::string text;
  bool line(std::string_view t) override {
    text += t;
    return true;
  }
};

TEST(CanLog, WriteAndParseRoundTrip) {
  StringLines out;
  CanLogWriter w(out, "can0");
  kp_can_frame f{0x20B, 8, {0xDE, 0xAD, 0xBE, 0xEF, 0, 1, 2, 3}};
  ASSERT_TRUE(w.write(f, 1436509052.249713));
  kp_can_frame g{0x208, 0, {}};
  ASSERT_TRUE(w.write(g, 1.9999996));
  const std::string text = out.text;
  EXPECT_EQ(text, "(1436509052.249713) can0 20B#DEADBEEF00010203\n(2.000000) can0 208#\n");
  CanLogEntry e;
  std::string err;
  ASSERT_TRUE(parse_can_log_line("(1436509052.249713) can0 20B#DEADBEEF00010203", e, err)) << err;
  EXPECT_EQ(e.interface_name, "can0");
  EXPECT_EQ(e.frame.id, 0x20Bu);
  EXPECT_EQ(e.frame.dlc, 8);
  EXPECT_EQ(e.frame.data[3], 0xEF);
  EXPECT_NEAR(e.time_s, 1436509052.249713, 1e-6);
  for (const char* bad :
       {"", "1.0 can0 123#00", "(1.0) can0 12#00", "(1.0) can0 123#0", "(1.0) can0 123#G0", "(x) can0 123#00",
        "(1.0) can0 123##0011", "(1.0) can0 123#R", "(1.0) can0 123#001122334455667788"}) {
    EXPECT_FALSE(parse_can_log_line(bad, e, err)) << bad;
    EXPECT_FALSE(err.empty());
  }
}

}  // namespace
}  // namespace kp

namespace kp {
namespace {

kp_can_frame pose_frame(int x, int y, double heading_rad, int mc_ms) {
  kp_can_pose p{static_cast<std::int16_t>(x), static_cast<std::int16_t>(y),
                static_cast<std::int16_t>(std::lround(heading_rad * 1e4)), static_cast<std::uint16_t>(mc_ms)};
  kp_can_frame f;
  kp_can_encode_pose(&p, kBase, &f);
  return f;
}

TEST(CanInput, PosesAreInterpolatedToCaptureTimes) {
  CanInput in(kBase, PoseInputConfig{});
  EXPECT_FALSE(in.pose_at(0).has_value());
  EXPECT_EQ(in.feed(pose_frame(1000, 500, 3.1, 10), 1000000), CanInput::Kind::kPose);
  EXPECT_EQ(in.feed(pose_frame(1100, 700, -3.1, 30), 1020000), CanInput::Kind::kPose);
  const auto mid = in.pose_at(1010000);
  ASSERT_TRUE(mid);
  EXPECT_NEAR(mid->x_mm, 1050, 1e-3);
  EXPECT_NEAR(mid->y_mm, 600, 1e-3);
  EXPECT_NEAR(std::fabs(std::remainder(mid->heading_rad, 2 * M_PI)), M_PI, 1e-3);  // through pi, not 0
  EXPECT_NEAR(in.pose_at(1050000)->x_mm, 1100, 1e-3);  // held 30 ms beyond the newest
  EXPECT_FALSE(in.pose_at(1100000).has_value());       // 80 ms beyond: stale
  EXPECT_EQ(in.feed(pose_frame(1100, 700, -3.1, 30), 1030000), CanInput::Kind::kIgnored);  // same mc_time
  EXPECT_EQ(in.stats().duplicates, 1u);
  for (int k = 0; k < 100; ++k) in.feed(pose_frame(k, 0, 0, 100 + k), 2000000 + 10000ll * k);  // ring wraps
  EXPECT_NEAR(in.pose_at(2000000 + 10000ll * 98 + 5000)->x_mm, 98.5, 1e-3);
  EXPECT_NEAR(in.pose_at(0).value_or(Pose2D{-1, -1, 0}).x_mm, -1, 1e-3);  // older than the history: none
}

TEST(CanInput, CommandsMalformedAndForeignFrames) {
  CanInput in(kBase, PoseInputConfig{});
  kp_can_frame f;
  kp_can_command c{KP_CAN_CMD_DISABLE, 0};
  kp_can_encode_command(&c, kBase, &f);
  EXPECT_EQ(in.feed(f, 0), CanInput::Kind::kCommand);
  EXPECT_FALSE(in.enabled());
  c = {KP_CAN_CMD_RESET_COUNTERS, 0};
  kp_can_encode_command(&c, kBase, &f);
  in.feed(f, 0);
  EXPECT_TRUE(in.take_reset_request());
  EXPECT_FALSE(in.take_reset_request());
  c = {KP_CAN_CMD_IDENTIFY, 2};
  kp_can_encode_command(&c, kBase, &f);
  in.feed(f, 5000000);
  EXPECT_EQ(in.identify_until_us(), 7000000);
  kp_can_frame bad = pose_frame(0, 0, 0, 1);
  bad.dlc = 6;
  EXPECT_EQ(in.feed(bad, 0), CanInput::Kind::kMalformed);
  bad = pose_frame(0, 0, 0, 1);
  kp_can_put16(bad.data + 4, 32000);  // heading beyond pi
  EXPECT_EQ(in.feed(bad, 0), CanInput::Kind::kMalformed);
  kp_can_frame other{0x123, 8, {}};
  EXPECT_EQ(in.feed(other, 0), CanInput::Kind::kIgnored);
  EXPECT_EQ(in.stats().malformed, 2u);
  EXPECT_EQ(in.stats().foreign, 1u);
  EXPECT_EQ(in.stats().commands, 3u);
  EXPECT_FALSE(in.pose_at(0).has_value());  // malformed poses were not taken
}

}  // namespace
}  // namespace kp

namespace kp {
namespace {

// A bus whose controller queue holds `room` frames until drain() is called.
class FakeBus : public CanTransport {
 public:
  explicit FakeBus(std::size_t room) : room_(room) {}
  SendResult send(const kp_can_frame& f) override {
    if (queued_ >= room_) {
      ++stats_.queue_full;
      return SendResult::kQueueFull;
    }
    ++queued_;
    ++stats_.sent;
    ids.push_back(f.id);
    sent.push_back(f);
    return SendResult::kSent;
  }
  bool receive(kp_can_frame&, std::int64_t&) override { return false; }
  void drain() { queued_ = 0; }
  std::vector<std::uint32_t> ids;
  std::vector<kp_can_frame> sent;

 private:
  std::size_t room_;
  std::size_t queued_ = 0;
};

TEST(TxQueue, PacedBurstsInPriorityOrderNeverOverflowASmallQueue) {
  FakeBus bus(10);  // an MCP2515's queue
  TxQueue tx(bus, 8);
  std::vector<kp_can_frame> frames(20);
  for (std::size_t i = 0; i < frames.size(); ++i)
    frames[i] = {0x209u + static_cast<std::uint32_t>(i % 5), 8, {}};
  tx.set_frame(frames.data(), frames.size());
  tx.set_status({0x208, 8, {}});
  EXPECT_EQ(tx.pump(), 21u - 8u);  // one tick: 8 frames, the status first
  EXPECT_EQ(bus.ids.front(), 0x208u);
  bus.drain();
  EXPECT_EQ(tx.pump(), 5u);
  bus.drain();
  EXPECT_EQ(tx.pump(), 0u);
  EXPECT_TRUE(tx.empty());
  EXPECT_EQ(bus.stats().sent, 21u);
  EXPECT_EQ(bus.stats().queue_full, 0u);  // pacing kept the queue from filling
}

// FRAME.latency is the age of the capture when FRAME actually goes out: a FRAME held by a full controller
// queue carries the time it waited (lower bounds only: a sleep lasts at least as long as asked).
TEST(TxQueue, FrameLatencyIsStampedWhenTheFrameIsSent) {
  FakeBus bus(1);
  TxQueue tx(bus, 8, KP_CAN_DEFAULT_BASE_ID + KP_CAN_FRAME);
  kp_can_frame frames[2] = {{0x209, 8, {}}, {0x20A, 8, {}}};  // ENEMY, then FRAME
  tx.set_frame(frames, 2, 5000);                              // captured 5 ms ago
  EXPECT_EQ(tx.pump(), 1u);                                   // ENEMY went out; FRAME waits for room
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  bus.drain();
  EXPECT_EQ(tx.pump(), 0u);
  ASSERT_EQ(bus.sent.size(), 2u);
  EXPECT_EQ(bus.sent[1].id, 0x20Au);
  kp_can_frame_header h{};
  bus.sent[1].data[0] = KP_CAN_PROTOCOL_VERSION;
  ASSERT_EQ(kp_can_decode_frame_header(&bus.sent[1], KP_CAN_DEFAULT_BASE_ID, &h), KP_CAN_OK);
  EXPECT_GE(h.latency_100us, 350);    // 5 ms before the queue and 30 ms in it
  EXPECT_EQ(bus.sent[0].data[4], 0);  // (only FRAME is stamped)
}

TEST(TxQueue, AFullQueueKeepsTheFrameAndStaleFramesAreDroppedAndCounted) {
  FakeBus bus(3);
  TxQueue tx(bus, 8);
  std::vector<kp_can_frame> frames(10, kp_can_frame{0x20B, 8, {}});
  tx.set_frame(frames.data(), frames.size());
  EXPECT_EQ(tx.pump(), 7u);  // 3 went out, the 4th met a full queue and waits
  EXPECT_EQ(bus.stats().queue_full, 1u);
  tx.set_frame(frames.data(), 4);  // the next frame's messages arrive: the 7 unsent ones are stale
  EXPECT_EQ(tx.stale_dropped(), 7u);
  EXPECT_EQ(bus.stats().dropped, 7u);
  bus.drain();
  EXPECT_EQ(tx.pump(), 1u);
  bus.drain();
  EXPECT_EQ(tx.pump(), 0u);
}

TEST(SocketCan, WithoutKernelSupportOrInterfaceOpenFailsWithAMessage) {
  SocketCanTransport t;
  std::string err;
  EXPECT_FALSE(t.open("kp-no-such-if0", kBase, err));
  EXPECT_NE(err.find("SocketCAN: "), std::string::npos) << err;  // no AF_CAN here, or no such interface
}

}  // namespace
}  // namespace kp

namespace kp {
namespace {

TEST(Backoff, DoublesUpToTheLongestWaitAndStartsAgainAfterASuccess) {
  Backoff b(50000, 500000);
  EXPECT_TRUE(b.due(0));
  std::int64_t t = 1000;
  const std::int64_t waits[] = {50000, 100000, 200000, 400000, 500000, 500000};
  for (const std::int64_t w : waits) {
    b.failed(t);
    EXPECT_FALSE(b.due(t + w - 1)) << w;
    EXPECT_TRUE(b.due(t + w)) << w;
    t += w;
  }
  b.reset();
  EXPECT_TRUE(b.due(t));
  b.failed(t);
  EXPECT_TRUE(b.due(t + 50000));
}

TEST(CanStatus, PlainUnitsArePackedRoundedAndSaturated) {
  StatusInputs in;
  in.pose = true;
  in.blind = true;
  in.sensor = KP_CAN_SENSOR_NONE;
  in.rate_hz = 29.8;
  in.latency_us = 1234.0;
  in.dropped_frames = 257;  // counters go out mod 256
  in.deadline_misses = 3;
  in.can_errors = 1000;
  in.pitch_deg = 14.6;
  const kp_can_status st = status_message(in);
  EXPECT_EQ(st.flags, KP_CAN_FLAG_ENABLED | KP_CAN_FLAG_POSE | KP_CAN_FLAG_BLIND);
  EXPECT_EQ(st.sensor, KP_CAN_SENSOR_NONE);
  EXPECT_EQ(st.rate_half_hz, 60);
  EXPECT_EQ(st.latency_100us, 12);
  EXPECT_EQ(st.dropped_frames, 1);
  EXPECT_EQ(st.can_errors, 1000 % 256);
  EXPECT_EQ(st.pitch_quarter_deg, 58);
  in.pitch_deg = 90.0;
  EXPECT_EQ(status_message(in).pitch_quarter_deg, 127);
  in.pitch_deg = INFINITY;
  EXPECT_EQ(status_message(in).pitch_quarter_deg, 127);
  in.pitch_deg = -INFINITY;
  EXPECT_EQ(status_message(in).pitch_quarter_deg, -128);
  in.latency_us = INFINITY;
  EXPECT_EQ(status_message(in).latency_100us, 65535);
}

}  // namespace
}  // namespace kp
