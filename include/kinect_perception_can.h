/* kinect-perception CAN protocol, version 2: ids, signal layouts, encode and decode (plain C99, no
 * dependencies).
 *
 * Versions: 2 adds the sensor state "stopped" (the last STATUS before the firmware exits), the MATCH
 * message (start cord, team colour, match time and phase from the board's GPIO), and the tracks of enemy
 * robots: ENEMY_TRACK (the nearest track's centre, velocity and id) and DET_TRACK (per tracked robot
 * detection: its track id, velocity and age); every version 1
 * message keeps its layout, so version 1 frames decode here (FRAME.version 1 or 2) and version 1 decoders
 * (kinect_perception_can_v1.dbc) still read every version 1 message of version 2.
 *
 * Classic CAN, 11-bit identifiers = base id (default 0x200, configurable) + the offsets below; a lower id
 * wins arbitration, so the motion controller's commands come first, then status, the nearest enemy and
 * detections. All signals are little-endian (Intel byte order), as in kinect_perception_can.dbc, which a test
 * keeps identical to the signal table KP_CAN_SIGNALS below. Physical value = raw * factor + offset.
 *
 * Per processed depth frame the firmware sends FRAME, then per detection DET_POS and DET_REL, and for an
 * enemy robot also DET_NEAR; ENEMY (the nearest enemy robot) and STATUS go out every cycle even without
 * frames. Timing: FRAME carries the time from capture to its own transmission (latency_100us), so the
 * receiver gets the capture time on its own clock as (receive time - latency). Poses from the motion
 * controller are stamped by the firmware on receipt (CAN latency is far below a frame); their mc_time_ms only
 * orders them and detects repeats.
 */
#ifndef KINECT_PERCEPTION_CAN_H
#define KINECT_PERCEPTION_CAN_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define KP_CAN_PROTOCOL_VERSION 2u
#define KP_CAN_DEFAULT_BASE_ID 0x200u
#define KP_CAN_MAX_DETECTIONS 63u /* detection index range 0..62 in 6 bits; 63 = none */

/* Id offsets from the base id. */
#define KP_CAN_COMMAND 0x00u /* in: motion controller -> perception */
#define KP_CAN_POSE 0x01u    /* in: robot pose in the field frame */
#define KP_CAN_MATCH 0x02u   /* out (version 2): start cord, colour, match time; every cycle, with [gpio] */
#define KP_CAN_ENEMY_TRACK 0x03u /* out (version 2): the nearest tracked enemy robot, per frame */
#define KP_CAN_STATUS 0x08u      /* out: every cycle */
#define KP_CAN_ENEMY 0x09u       /* out: nearest enemy robot, every cycle */
#define KP_CAN_FRAME 0x0Au       /* out: header of one processed frame */
#define KP_CAN_DET_POS 0x0Bu     /* out: per detection: class, field position, height */
#define KP_CAN_DET_REL 0x0Cu     /* out: per detection: range, bearing, radius, fit quality */
#define KP_CAN_DET_NEAR 0x0Du    /* out: per enemy-robot detection: its nearest point */
#define KP_CAN_DET_TRACK 0x0Eu   /* out (version 2): per tracked enemy-robot detection: track id, velocity */

/* Classes (DET_POS.class). */
#define KP_CAN_CLASS_PAWN 0u
#define KP_CAN_CLASS_TWO_PAWNS 1u
#define KP_CAN_CLASS_KING 2u
#define KP_CAN_CLASS_KING_ON_PAWN 3u
#define KP_CAN_CLASS_KING_ON_TWO_PAWNS 4u
#define KP_CAN_CLASS_ROBOT 5u

/* COMMAND.command values. */
#define KP_CAN_CMD_DISABLE 0u        /* stop sending detections (status continues) */
#define KP_CAN_CMD_ENABLE 1u         /* send detections (the default) */
#define KP_CAN_CMD_RESET_COUNTERS 2u /* zero the status counters */
#define KP_CAN_CMD_IDENTIFY 3u       /* blink the Kinect LED for a few seconds */

/* STATUS.sensor values. */
#define KP_CAN_SENSOR_OK 0u
#define KP_CAN_SENSOR_NONE 1u    /* no Kinect (unplugged, dead): reopening with back-off */
#define KP_CAN_SENSOR_STALLED 2u /* open, but no frame for longer than two periods */
#define KP_CAN_SENSOR_END 3u     /* end of a replayed dump */
#define KP_CAN_SENSOR_STOPPED 4u /* version 2: the firmware is stopping (the last STATUS, enabled 0) */

/* MATCH.phase values (version 2). */
#define KP_CAN_MATCH_WAITING 0u /* the start cord has not been pulled yet */
#define KP_CAN_MATCH_RUNNING 1u /* the cord was pulled: match_time counts */
#define KP_CAN_MATCH_OVER 2u    /* match_length has passed since the pull */

/* MATCH.colour values: the team colour switch (the 2011 rules' two colours). */
#define KP_CAN_COLOUR_RED 0u
#define KP_CAN_COLOUR_BLUE 1u

/* FRAME.flags and STATUS.flags bits. */
#define KP_CAN_FLAG_POSE 0x01u      /* a pose was used: DET_POS holds field coordinates, else robot frame */
#define KP_CAN_FLAG_FLOOR 0x02u     /* heights from the fitted floor (else the configured mount) */
#define KP_CAN_FLAG_TRUNCATED 0x04u /* more detections than sent */
#define KP_CAN_FLAG_BLIND 0x08u     /* most of the view too close or without data */
#define KP_CAN_FLAG_ENABLED 0x10u   /* detections are being sent */
#define KP_CAN_FLAG_BUS_ERROR 0x20u /* a CAN error frame (bus-off, error passive) since the last status */
/* version 2, STATUS only: the accelerometer reads and aims the frames (clear: none, one that reads zeros such
 * as a Kinect 1473's, or attitude.mode floor or fixed; the floor fit alone then aims them) */
#define KP_CAN_FLAG_ACCEL 0x40u

/* One classic CAN frame. */
typedef struct {
  uint32_t id; /* 11-bit identifier */
  uint8_t dlc; /* data length, 0..8 */
  uint8_t data[8];
} kp_can_frame;

/* The signal table: message offset, dlc, name, start bit, length, signed, factor, offset, min, max, unit. */
#define KP_CAN_SIGNALS(X)                                            \
  X(COMMAND, 2, command, 0, 8, 0, 1, 0, 0, 3, "")                    \
  X(COMMAND, 2, argument, 8, 8, 0, 1, 0, 0, 255, "")                 \
  X(POSE, 8, x, 0, 16, 1, 1, 0, -32768, 32767, "mm")                 \
  X(POSE, 8, y, 16, 16, 1, 1, 0, -32768, 32767, "mm")                \
  X(POSE, 8, heading, 32, 16, 1, 0.0001, 0, -3.2768, 3.2767, "rad")  \
  X(POSE, 8, mc_time, 48, 16, 0, 1, 0, 0, 65535, "ms")               \
  X(MATCH, 4, phase, 0, 2, 0, 1, 0, 0, 2, "")                        \
  X(MATCH, 4, cord_in, 2, 1, 0, 1, 0, 0, 1, "")                      \
  X(MATCH, 4, colour, 3, 1, 0, 1, 0, 0, 1, "")                       \
  X(MATCH, 4, match_time, 8, 16, 0, 0.1, 0, 0, 6553.5, "s")          \
  X(MATCH, 4, match_length, 24, 8, 0, 1, 0, 0, 255, "s")             \
  X(STATUS, 8, flags, 0, 8, 0, 1, 0, 0, 255, "")                     \
  X(STATUS, 8, sensor, 8, 4, 0, 1, 0, 0, 15, "")                     \
  X(STATUS, 8, rate, 12, 8, 0, 0.5, 0, 0, 127.5, "Hz")               \
  X(STATUS, 8, latency, 20, 12, 0, 0.1, 0, 0, 409.5, "ms")           \
  X(STATUS, 8, dropped_frames, 32, 8, 0, 1, 0, 0, 255, "")           \
  X(STATUS, 8, deadline_misses, 40, 8, 0, 1, 0, 0, 255, "")          \
  X(STATUS, 8, can_errors, 48, 8, 0, 1, 0, 0, 255, "")               \
  X(STATUS, 8, pitch, 56, 8, 1, 0.25, 0, -32, 31.75, "deg")          \
  X(ENEMY, 8, nearest_x, 0, 16, 1, 1, 0, -32768, 32767, "mm")        \
  X(ENEMY, 8, nearest_y, 16, 16, 1, 1, 0, -32768, 32767, "mm")       \
  X(ENEMY, 8, range, 32, 16, 0, 1, 0, 0, 65535, "mm")                \
  X(ENEMY, 8, bearing, 48, 16, 1, 0.01, 0, -327.68, 327.67, "deg")   \
  X(FRAME, 8, version, 0, 8, 0, 1, 0, 0, 255, "")                    \
  X(FRAME, 8, sequence, 8, 8, 0, 1, 0, 0, 255, "")                   \
  X(FRAME, 8, count, 16, 8, 0, 1, 0, 0, 255, "")                     \
  X(FRAME, 8, flags, 24, 8, 0, 1, 0, 0, 255, "")                     \
  X(FRAME, 8, latency, 32, 16, 0, 0.1, 0, 0, 6553.5, "ms")           \
  X(FRAME, 8, capture_time, 48, 16, 0, 1, 0, 0, 65535, "ms")         \
  X(DET_POS, 8, index, 0, 6, 0, 1, 0, 0, 63, "")                     \
  X(DET_POS, 8, sequence, 6, 2, 0, 1, 0, 0, 3, "")                   \
  X(DET_POS, 8, class, 8, 8, 0, 1, 0, 0, 5, "")                      \
  X(DET_POS, 8, x, 16, 16, 1, 1, 0, -32768, 32767, "mm")             \
  X(DET_POS, 8, y, 32, 16, 1, 1, 0, -32768, 32767, "mm")             \
  X(DET_POS, 8, height, 48, 16, 0, 1, 0, 0, 65535, "mm")             \
  X(DET_REL, 8, index, 0, 6, 0, 1, 0, 0, 63, "")                     \
  X(DET_REL, 8, sequence, 6, 2, 0, 1, 0, 0, 3, "")                   \
  X(DET_REL, 8, range, 8, 16, 0, 1, 0, 0, 65535, "mm")               \
  X(DET_REL, 8, bearing, 24, 16, 1, 0.01, 0, -327.68, 327.67, "deg") \
  X(DET_REL, 8, radius, 40, 8, 0, 1, 0, 0, 255, "mm")                \
  X(DET_REL, 8, fit_rms, 48, 8, 0, 0.25, 0, 0, 63.75, "mm")          \
  X(DET_REL, 8, pixels, 56, 8, 0, 64, 0, 0, 16320, "px")             \
  X(DET_NEAR, 7, index, 0, 6, 0, 1, 0, 0, 63, "")                    \
  X(DET_NEAR, 7, sequence, 6, 2, 0, 1, 0, 0, 3, "")                  \
  X(DET_NEAR, 7, nearest_x, 8, 16, 1, 1, 0, -32768, 32767, "mm")     \
  X(DET_NEAR, 7, nearest_y, 24, 16, 1, 1, 0, -32768, 32767, "mm")    \
  X(DET_NEAR, 7, width, 40, 16, 0, 1, 0, 0, 65535, "mm")             \
  X(ENEMY_TRACK, 8, x, 0, 16, 1, 1, 0, -32768, 32767, "mm")          \
  X(ENEMY_TRACK, 8, y, 16, 16, 1, 1, 0, -32768, 32767, "mm")         \
  X(ENEMY_TRACK, 8, vx, 32, 12, 1, 1, 0, -2048, 2047, "mm/s")        \
  X(ENEMY_TRACK, 8, vy, 44, 12, 1, 1, 0, -2048, 2047, "mm/s")        \
  X(ENEMY_TRACK, 8, track_id, 56, 8, 0, 1, 0, 0, 255, "")            \
  X(DET_TRACK, 7, index, 0, 6, 0, 1, 0, 0, 63, "")                   \
  X(DET_TRACK, 7, sequence, 6, 2, 0, 1, 0, 0, 3, "")                 \
  X(DET_TRACK, 7, track_id, 8, 8, 0, 1, 0, 0, 255, "")               \
  X(DET_TRACK, 7, vx, 16, 16, 1, 1, 0, -32768, 32767, "mm/s")        \
  X(DET_TRACK, 7, vy, 32, 16, 1, 1, 0, -32768, 32767, "mm/s")        \
  X(DET_TRACK, 7, track_age, 48, 8, 0, 1, 0, 0, 255, "frames")

/* ---- decoded messages (integer fields in the units of their names) ---- */

typedef struct {
  uint8_t command;  /* KP_CAN_CMD_* */
  uint8_t argument; /* command-specific (IDENTIFY: seconds) */
} kp_can_command;

typedef struct {
  int16_t x_mm;          /* field frame */
  int16_t y_mm;          /* field frame */
  int16_t heading_e4rad; /* counter-clockwise from field +x, 1e-4 rad */
  uint16_t mc_time_ms;   /* the motion controller's clock, wraps */
} kp_can_pose;

typedef struct {
  uint8_t phase;             /* KP_CAN_MATCH_* */
  uint8_t cord_in;           /* 1: the start cord is in its socket (debounced) */
  uint8_t colour;            /* KP_CAN_COLOUR_* */
  uint16_t match_time_100ms; /* since the pull, 0.1 s (0 while waiting; match_length once over) */
  uint8_t match_length_s;    /* the configured match length (s) */
} kp_can_match;

typedef struct {
  uint8_t flags;            /* KP_CAN_FLAG_* */
  uint8_t sensor;           /* KP_CAN_SENSOR_* (4 bits) */
  uint8_t rate_half_hz;     /* processed frames per second, 0.5 Hz units */
  uint16_t latency_100us;   /* capture -> last frame sent, last cycle, 0.1 ms units (12 bits, saturates) */
  uint8_t dropped_frames;   /* frames lost or skipped, counter mod 256 */
  uint8_t deadline_misses;  /* cycles over budget, counter mod 256 */
  uint8_t can_errors;       /* transmit drops and error frames, counter mod 256 */
  int8_t pitch_quarter_deg; /* sensor pitch in use, 0.25 degree units (saturates at -32 / 31.75) */
} kp_can_status;

typedef struct {
  int16_t nearest_x_mm; /* robot frame */
  int16_t nearest_y_mm; /* robot frame */
  uint16_t range_mm;    /* 0xFFFF: no enemy seen */
  int16_t bearing_cdeg; /* counter-clockwise from robot +x, 0.01 degree */
} kp_can_enemy;

typedef struct {
  uint8_t version;        /* KP_CAN_PROTOCOL_VERSION */
  uint8_t sequence;       /* frame counter mod 256 */
  uint8_t count;          /* detections that follow */
  uint8_t flags;          /* KP_CAN_FLAG_* */
  uint16_t latency_100us; /* capture -> this message, 0.1 ms */
  uint16_t capture_ms;    /* capture time on the firmware's clock, ms mod 65536 */
} kp_can_frame_header;

typedef struct {
  uint8_t index;    /* 0..62, order of increasing range */
  uint8_t sequence; /* FRAME.sequence mod 4 */
  uint8_t cls;      /* KP_CAN_CLASS_* */
  int16_t x_mm;     /* field frame with KP_CAN_FLAG_POSE, else robot frame */
  int16_t y_mm;
  uint16_t height_mm;
} kp_can_det_pos;

typedef struct {
  uint8_t index;
  uint8_t sequence;
  uint16_t range_mm;          /* robot origin -> centre, horizontal */
  int16_t bearing_cdeg;       /* counter-clockwise from robot +x, 0.01 degree */
  uint8_t radius_mm;          /* fitted socket radius, 0 for the robot */
  uint8_t fit_rms_quarter_mm; /* circle fit residual, 0.25 mm (saturates) */
  uint8_t pixels_64;          /* cluster size / 64 (saturates) */
} kp_can_det_rel;

typedef struct {
  uint8_t index;
  uint8_t sequence;
  int16_t nearest_x_mm; /* robot frame */
  int16_t nearest_y_mm;
  uint16_t width_mm; /* footprint extent across the line of sight */
} kp_can_det_near;

typedef struct {
  int16_t x_mm; /* the track's centre: field frame with KP_CAN_FLAG_POSE, else robot frame */
  int16_t y_mm;
  int16_t vx_mm_s; /* its velocity in the same frame; 12 bits on the bus: -2048..2047 (saturated) */
  int16_t vy_mm_s;
  uint8_t track_id; /* 1-255; 0: no tracked robot */
} kp_can_enemy_track;

typedef struct {
  uint8_t index; /* the detection's index, as in its DET_POS */
  uint8_t sequence;
  uint8_t track_id; /* 1-255 */
  int16_t vx_mm_s;  /* field frame with KP_CAN_FLAG_POSE, else robot frame */
  int16_t vy_mm_s;
  uint8_t track_age; /* frames since the track began (saturates) */
} kp_can_det_track;

/* Decode results. */
#define KP_CAN_OK 0
#define KP_CAN_ERR_ID (-1)      /* not this message */
#define KP_CAN_ERR_DLC (-2)     /* wrong data length */
#define KP_CAN_ERR_VALUE (-3)   /* a field out of its range */
#define KP_CAN_ERR_VERSION (-4) /* FRAME of a protocol version this header does not know */

/* ---- byte helpers (little-endian) ---- */

static inline void kp_can_put16(uint8_t* d, uint16_t v) {
  d[0] = (uint8_t)(v & 0xFFu);
  d[1] = (uint8_t)(v >> 8);
}
static inline uint16_t kp_can_get16(const uint8_t* d) {
  return (uint16_t)(d[0] | ((uint16_t)d[1] << 8));
}

static inline void kp_can_init(kp_can_frame* f, uint32_t base, uint32_t offset, uint8_t dlc) {
  uint8_t i;
  f->id = (base + offset) & 0x7FFu;
  f->dlc = dlc;
  for (i = 0; i < 8u; ++i) f->data[i] = 0;
}

static inline int kp_can_check(const kp_can_frame* f, uint32_t base, uint32_t offset, uint8_t dlc) {
  if (f->id != ((base + offset) & 0x7FFu)) return KP_CAN_ERR_ID;
  if (f->dlc != dlc) return KP_CAN_ERR_DLC;
  return KP_CAN_OK;
}

/* ---- COMMAND ---- */

static inline void kp_can_encode_command(const kp_can_command* m, uint32_t base, kp_can_frame* f) {
  kp_can_init(f, base, KP_CAN_COMMAND, 2);
  f->data[0] = m->command;
  f->data[1] = m->argument;
}
static inline int kp_can_decode_command(const kp_can_frame* f, uint32_t base, kp_can_command* m) {
  int r = kp_can_check(f, base, KP_CAN_COMMAND, 2);
  if (r != KP_CAN_OK) return r;
  if (f->data[0] > KP_CAN_CMD_IDENTIFY) return KP_CAN_ERR_VALUE;
  m->command = f->data[0];
  m->argument = f->data[1];
  return KP_CAN_OK;
}

/* ---- POSE ---- */

static inline void kp_can_encode_pose(const kp_can_pose* m, uint32_t base, kp_can_frame* f) {
  kp_can_init(f, base, KP_CAN_POSE, 8);
  kp_can_put16(f->data + 0, (uint16_t)m->x_mm);
  kp_can_put16(f->data + 2, (uint16_t)m->y_mm);
  kp_can_put16(f->data + 4, (uint16_t)m->heading_e4rad);
  kp_can_put16(f->data + 6, m->mc_time_ms);
}
static inline int kp_can_decode_pose(const kp_can_frame* f, uint32_t base, kp_can_pose* m) {
  int r = kp_can_check(f, base, KP_CAN_POSE, 8);
  int16_t h;
  if (r != KP_CAN_OK) return r;
  h = (int16_t)kp_can_get16(f->data + 4);
  if (h < -31416 || h > 31416) return KP_CAN_ERR_VALUE; /* beyond +-pi */
  m->x_mm = (int16_t)kp_can_get16(f->data + 0);
  m->y_mm = (int16_t)kp_can_get16(f->data + 2);
  m->heading_e4rad = h;
  m->mc_time_ms = kp_can_get16(f->data + 6);
  return KP_CAN_OK;
}

/* ---- MATCH (version 2) ---- */

static inline void kp_can_encode_match(const kp_can_match* m, uint32_t base, kp_can_frame* f) {
  kp_can_init(f, base, KP_CAN_MATCH, 4);
  f->data[0] = (uint8_t)((m->phase & 0x03u) | ((m->cord_in & 0x01u) << 2) | ((m->colour & 0x01u) << 3));
  kp_can_put16(f->data + 1, m->match_time_100ms);
  f->data[3] = m->match_length_s;
}
static inline int kp_can_decode_match(const kp_can_frame* f, uint32_t base, kp_can_match* m) {
  int r = kp_can_check(f, base, KP_CAN_MATCH, 4);
  if (r != KP_CAN_OK) return r;
  if ((f->data[0] & 0x03u) > KP_CAN_MATCH_OVER || (f->data[0] & 0xF0u) != 0) return KP_CAN_ERR_VALUE;
  m->phase = (uint8_t)(f->data[0] & 0x03u);
  m->cord_in = (uint8_t)((f->data[0] >> 2) & 0x01u);
  m->colour = (uint8_t)((f->data[0] >> 3) & 0x01u);
  m->match_time_100ms = kp_can_get16(f->data + 1);
  m->match_length_s = f->data[3];
  return KP_CAN_OK;
}

/* ---- STATUS ---- */

static inline void kp_can_encode_status(const kp_can_status* m, uint32_t base, kp_can_frame* f) {
  uint16_t lat = m->latency_100us > 4095u ? 4095u : m->latency_100us;
  kp_can_init(f, base, KP_CAN_STATUS, 8);
  f->data[0] = m->flags;
  f->data[1] = (uint8_t)((m->sensor & 0x0Fu) | ((m->rate_half_hz & 0x0Fu) << 4));
  f->data[2] = (uint8_t)((m->rate_half_hz >> 4) | ((lat & 0x0Fu) << 4));
  f->data[3] = (uint8_t)(lat >> 4);
  f->data[4] = m->dropped_frames;
  f->data[5] = m->deadline_misses;
  f->data[6] = m->can_errors;
  f->data[7] = (uint8_t)m->pitch_quarter_deg;
}
static inline int kp_can_decode_status(const kp_can_frame* f, uint32_t base, kp_can_status* m) {
  int r = kp_can_check(f, base, KP_CAN_STATUS, 8);
  if (r != KP_CAN_OK) return r;
  m->flags = f->data[0];
  m->sensor = (uint8_t)(f->data[1] & 0x0Fu);
  m->rate_half_hz = (uint8_t)((f->data[1] >> 4) | ((f->data[2] & 0x0Fu) << 4));
  m->latency_100us = (uint16_t)((f->data[2] >> 4) | ((uint16_t)f->data[3] << 4));
  m->dropped_frames = f->data[4];
  m->deadline_misses = f->data[5];
  m->can_errors = f->data[6];
  m->pitch_quarter_deg = (int8_t)f->data[7];
  if (m->sensor > KP_CAN_SENSOR_STOPPED) return KP_CAN_ERR_VALUE;
  return KP_CAN_OK;
}

/* ---- ENEMY ---- */

static inline void kp_can_encode_enemy(const kp_can_enemy* m, uint32_t base, kp_can_frame* f) {
  kp_can_init(f, base, KP_CAN_ENEMY, 8);
  kp_can_put16(f->data + 0, (uint16_t)m->nearest_x_mm);
  kp_can_put16(f->data + 2, (uint16_t)m->nearest_y_mm);
  kp_can_put16(f->data + 4, m->range_mm);
  kp_can_put16(f->data + 6, (uint16_t)m->bearing_cdeg);
}
static inline int kp_can_decode_enemy(const kp_can_frame* f, uint32_t base, kp_can_enemy* m) {
  int r = kp_can_check(f, base, KP_CAN_ENEMY, 8);
  if (r != KP_CAN_OK) return r;
  m->nearest_x_mm = (int16_t)kp_can_get16(f->data + 0);
  m->nearest_y_mm = (int16_t)kp_can_get16(f->data + 2);
  m->range_mm = kp_can_get16(f->data + 4);
  m->bearing_cdeg = (int16_t)kp_can_get16(f->data + 6);
  if (m->bearing_cdeg < -18000 || m->bearing_cdeg > 18000) return KP_CAN_ERR_VALUE;
  return KP_CAN_OK;
}

/* ---- FRAME ---- */

static inline void kp_can_encode_frame_header(const kp_can_frame_header* m, uint32_t base, kp_can_frame* f) {
  kp_can_init(f, base, KP_CAN_FRAME, 8);
  f->data[0] = m->version;
  f->data[1] = m->sequence;
  f->data[2] = m->count;
  f->data[3] = m->flags;
  kp_can_put16(f->data + 4, m->latency_100us);
  kp_can_put16(f->data + 6, m->capture_ms);
}
static inline int kp_can_decode_frame_header(const kp_can_frame* f, uint32_t base, kp_can_frame_header* m) {
  int r = kp_can_check(f, base, KP_CAN_FRAME, 8);
  if (r != KP_CAN_OK) return r;
  if (f->data[0] < 1u || f->data[0] > KP_CAN_PROTOCOL_VERSION) return KP_CAN_ERR_VERSION;
  if (f->data[2] > KP_CAN_MAX_DETECTIONS) return KP_CAN_ERR_VALUE;
  m->version = f->data[0];
  m->sequence = f->data[1];
  m->count = f->data[2];
  m->flags = f->data[3];
  m->latency_100us = kp_can_get16(f->data + 4);
  m->capture_ms = kp_can_get16(f->data + 6);
  return KP_CAN_OK;
}

/* ---- DET_POS / DET_REL / DET_NEAR ---- */

static inline uint8_t kp_can_index_byte(uint8_t index, uint8_t sequence) {
  return (uint8_t)((index & 0x3Fu) | ((sequence & 0x03u) << 6));
}

static inline void kp_can_encode_det_pos(const kp_can_det_pos* m, uint32_t base, kp_can_frame* f) {
  kp_can_init(f, base, KP_CAN_DET_POS, 8);
  f->data[0] = kp_can_index_byte(m->index, m->sequence);
  f->data[1] = m->cls;
  kp_can_put16(f->data + 2, (uint16_t)m->x_mm);
  kp_can_put16(f->data + 4, (uint16_t)m->y_mm);
  kp_can_put16(f->data + 6, m->height_mm);
}
static inline int kp_can_decode_det_pos(const kp_can_frame* f, uint32_t base, kp_can_det_pos* m) {
  int r = kp_can_check(f, base, KP_CAN_DET_POS, 8);
  if (r != KP_CAN_OK) return r;
  if ((f->data[0] & 0x3Fu) >= KP_CAN_MAX_DETECTIONS || f->data[1] > KP_CAN_CLASS_ROBOT)
    return KP_CAN_ERR_VALUE;
  m->index = (uint8_t)(f->data[0] & 0x3Fu);
  m->sequence = (uint8_t)(f->data[0] >> 6);
  m->cls = f->data[1];
  m->x_mm = (int16_t)kp_can_get16(f->data + 2);
  m->y_mm = (int16_t)kp_can_get16(f->data + 4);
  m->height_mm = kp_can_get16(f->data + 6);
  return KP_CAN_OK;
}

static inline void kp_can_encode_det_rel(const kp_can_det_rel* m, uint32_t base, kp_can_frame* f) {
  kp_can_init(f, base, KP_CAN_DET_REL, 8);
  f->data[0] = kp_can_index_byte(m->index, m->sequence);
  kp_can_put16(f->data + 1, m->range_mm);
  kp_can_put16(f->data + 3, (uint16_t)m->bearing_cdeg);
  f->data[5] = m->radius_mm;
  f->data[6] = m->fit_rms_quarter_mm;
  f->data[7] = m->pixels_64;
}
static inline int kp_can_decode_det_rel(const kp_can_frame* f, uint32_t base, kp_can_det_rel* m) {
  int r = kp_can_check(f, base, KP_CAN_DET_REL, 8);
  if (r != KP_CAN_OK) return r;
  if ((f->data[0] & 0x3Fu) >= KP_CAN_MAX_DETECTIONS) return KP_CAN_ERR_VALUE;
  m->index = (uint8_t)(f->data[0] & 0x3Fu);
  m->sequence = (uint8_t)(f->data[0] >> 6);
  m->range_mm = kp_can_get16(f->data + 1);
  m->bearing_cdeg = (int16_t)kp_can_get16(f->data + 3);
  m->radius_mm = f->data[5];
  m->fit_rms_quarter_mm = f->data[6];
  m->pixels_64 = f->data[7];
  if (m->bearing_cdeg < -18000 || m->bearing_cdeg > 18000) return KP_CAN_ERR_VALUE;
  return KP_CAN_OK;
}

static inline void kp_can_encode_det_near(const kp_can_det_near* m, uint32_t base, kp_can_frame* f) {
  kp_can_init(f, base, KP_CAN_DET_NEAR, 7);
  f->data[0] = kp_can_index_byte(m->index, m->sequence);
  kp_can_put16(f->data + 1, (uint16_t)m->nearest_x_mm);
  kp_can_put16(f->data + 3, (uint16_t)m->nearest_y_mm);
  kp_can_put16(f->data + 5, m->width_mm);
}
static inline int kp_can_decode_det_near(const kp_can_frame* f, uint32_t base, kp_can_det_near* m) {
  int r = kp_can_check(f, base, KP_CAN_DET_NEAR, 7);
  if (r != KP_CAN_OK) return r;
  if ((f->data[0] & 0x3Fu) >= KP_CAN_MAX_DETECTIONS) return KP_CAN_ERR_VALUE;
  m->index = (uint8_t)(f->data[0] & 0x3Fu);
  m->sequence = (uint8_t)(f->data[0] >> 6);
  m->nearest_x_mm = (int16_t)kp_can_get16(f->data + 1);
  m->nearest_y_mm = (int16_t)kp_can_get16(f->data + 3);
  m->width_mm = kp_can_get16(f->data + 5);
  return KP_CAN_OK;
}

/* ---- ENEMY_TRACK / DET_TRACK (version 2) ---- */

static inline uint16_t kp_can_sat12(int16_t v) { /* -2048..2047 as 12 bits */
  if (v < -2048) v = -2048;
  if (v > 2047) v = 2047;
  return (uint16_t)((uint16_t)v & 0x0FFFu);
}
static inline int16_t kp_can_signed12(uint16_t raw) {
  return (int16_t)((raw & 0x800u) ? (int32_t)raw - 4096 : (int32_t)raw);
}

static inline void kp_can_encode_enemy_track(const kp_can_enemy_track* m, uint32_t base, kp_can_frame* f) {
  uint16_t vx, vy;
  kp_can_init(f, base, KP_CAN_ENEMY_TRACK, 8);
  kp_can_put16(f->data + 0, (uint16_t)m->x_mm);
  kp_can_put16(f->data + 2, (uint16_t)m->y_mm);
  vx = kp_can_sat12(m->vx_mm_s);
  vy = kp_can_sat12(m->vy_mm_s);
  f->data[4] = (uint8_t)(vx & 0xFFu);
  f->data[5] = (uint8_t)((vx >> 8) | ((vy & 0x0Fu) << 4));
  f->data[6] = (uint8_t)(vy >> 4);
  f->data[7] = m->track_id;
}
static inline int kp_can_decode_enemy_track(const kp_can_frame* f, uint32_t base, kp_can_enemy_track* m) {
  int r = kp_can_check(f, base, KP_CAN_ENEMY_TRACK, 8);
  if (r != KP_CAN_OK) return r;
  m->x_mm = (int16_t)kp_can_get16(f->data + 0);
  m->y_mm = (int16_t)kp_can_get16(f->data + 2);
  m->vx_mm_s = kp_can_signed12((uint16_t)(f->data[4] | ((uint16_t)(f->data[5] & 0x0Fu) << 8)));
  m->vy_mm_s = kp_can_signed12((uint16_t)((f->data[5] >> 4) | ((uint16_t)f->data[6] << 4)));
  m->track_id = f->data[7];
  return KP_CAN_OK;
}

static inline void kp_can_encode_det_track(const kp_can_det_track* m, uint32_t base, kp_can_frame* f) {
  kp_can_init(f, base, KP_CAN_DET_TRACK, 7);
  f->data[0] = kp_can_index_byte(m->index, m->sequence);
  f->data[1] = m->track_id;
  kp_can_put16(f->data + 2, (uint16_t)m->vx_mm_s);
  kp_can_put16(f->data + 4, (uint16_t)m->vy_mm_s);
  f->data[6] = m->track_age;
}
static inline int kp_can_decode_det_track(const kp_can_frame* f, uint32_t base, kp_can_det_track* m) {
  int r = kp_can_check(f, base, KP_CAN_DET_TRACK, 7);
  if (r != KP_CAN_OK) return r;
  if ((f->data[0] & 0x3Fu) >= KP_CAN_MAX_DETECTIONS || f->data[1] == 0u) return KP_CAN_ERR_VALUE;
  m->index = (uint8_t)(f->data[0] & 0x3Fu);
  m->sequence = (uint8_t)(f->data[0] >> 6);
  m->track_id = f->data[1];
  m->vx_mm_s = (int16_t)kp_can_get16(f->data + 2);
  m->vy_mm_s = (int16_t)kp_can_get16(f->data + 4);
  m->track_age = f->data[6];
  return KP_CAN_OK;
}

#ifdef __cplusplus
}
#endif

#endif /* KINECT_PERCEPTION_CAN_H */
