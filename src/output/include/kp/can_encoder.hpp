// Turns a processed frame into the CAN frames of the protocol in kinect_perception_can.h (priority order).
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "kinect_perception_can.h"
#include "kp/can_config.hpp"
#include "kp/pipeline.hpp"

namespace kp {

/// Per-frame values the encoder does not find in the FrameResult.
struct CanFrameInfo {
  std::uint8_t sequence = 0;        ///< frame counter mod 256
  std::uint16_t latency_100us = 0;  ///< capture -> FRAME transmission (0.1 ms)
  std::uint16_t capture_ms = 0;     ///< capture time on the firmware's clock (ms mod 65536)
  bool blind = false;               ///< most of the view too close or without data
  bool enabled = true;              ///< detections are being sent
  double match_time_s = -1.0;       ///< the match clock at the capture (s; < 0: no start cord)
};

/// What a STATUS message reports, in plain units; status_message() packs it.
struct StatusInputs {
  bool enabled = true, pose = false, floor_fitted = false, blind = false, bus_error = false;
  bool accel = false;  ///< the accelerometer reads and aims the frames (KP_CAN_FLAG_ACCEL, version 2)
  std::uint8_t sensor = KP_CAN_SENSOR_OK;                                 ///< KP_CAN_SENSOR_*
  double rate_hz = 0.0;                                                   ///< processed frames per second
  double latency_us = 0.0;                                                ///< capture -> last frame sent (us)
  std::uint64_t dropped_frames = 0, deadline_misses = 0, can_errors = 0;  ///< counters (sent mod 256)
  double pitch_deg = 0.0;                                                 ///< sensor pitch in use (degrees)
};

/// The STATUS message of the inputs (rounded, saturated, counters mod 256).
kp_can_status status_message(const StatusInputs& in);

/// What a MATCH message reports (protocol version 2), in plain units; match_message() packs it.
struct MatchInputs {
  std::uint8_t phase = KP_CAN_MATCH_WAITING;  ///< KP_CAN_MATCH_*
  bool cord_in = false;                       ///< the start cord is in its socket (debounced)
  std::uint8_t colour = KP_CAN_COLOUR_RED;    ///< KP_CAN_COLOUR_* (the team switch)
  double time_s = 0.0;                        ///< since the pull (s)
  double length_s = 90.0;                     ///< the match length (s)
};

/// The MATCH message of the inputs (rounded, saturated).
kp_can_match match_message(const MatchInputs& in);

/// Frames one processed frame needs, at most.
inline constexpr std::size_t kMaxCanFramesPerFrame = 3 + 4 * KP_CAN_MAX_DETECTIONS;

/// Saturating round-to-nearest conversion of a physical value in the given units.
std::int16_t can_i16(double v);
std::uint16_t can_u16(double v);
std::uint8_t can_u8(double v);

/// Builds the frames; does not allocate.
class CanEncoder {
 public:
  explicit CanEncoder(const CanConfig& cfg);

  /// ENEMY, ENEMY_TRACK, FRAME, then DET_POS + DET_REL (+ DET_NEAR for a robot, + DET_TRACK for a tracked
  /// one) per detection, nearest first.
  /// Returns the number of frames written (out must hold kMaxCanFramesPerFrame).
  std::size_t encode_frame(const FrameResult& r, const CanFrameInfo& info, std::span<kp_can_frame> out) const;

  /// The nearest enemy robot of a frame (range 0xFFFF when there is none).
  kp_can_enemy enemy(const FrameResult& r) const;
  /// The nearest tracked enemy robot of a frame (track id 0 when there is none).
  kp_can_enemy_track enemy_track(const FrameResult& r) const;

  kp_can_frame encode_status(const kp_can_status& s) const;
  kp_can_frame encode_match(const kp_can_match& m) const;
  std::uint32_t base() const { return base_; }

 private:
  std::uint32_t base_;
  std::size_t max_det_;
};

/// The DBC description of the protocol, generated from KP_CAN_SIGNALS for the given base id.
std::string can_dbc_text(std::uint32_t base = KP_CAN_DEFAULT_BASE_ID);

}  // namespace kp
