// The output seam of replay and run: one publisher composes a frame's STATUS, FRAME and detection messages
// and hands them, with the frame's result, to every sink (JSON Lines, a candump log, the CAN bus).
#pragma once

#include <fmt/format.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "kinect_perception_can.h"
#include "kp/can_config.hpp"
#include "kp/can_encoder.hpp"
#include "kp/can_log.hpp"
#include "kp/classifier.hpp"
#include "kp/line_output.hpp"
#include "kp/pipeline.hpp"

namespace kp {

/// One processed frame as the sinks get it.
struct PublishedFrame {
  std::uint32_t index = 0;                                  ///< frames published so far
  const FrameResult* result = nullptr;                      ///< what the pipeline found
  std::span<const kp_can_frame> can;                        ///< ENEMY, FRAME, DET_* in sending order
  double time_s = 0.0;                                      ///< when the messages go out (s, the log's clock)
  std::int64_t latency_us = 0;                              ///< capture -> messages composed (us)
  std::optional<std::span<const ClusterVerdict>> verdicts;  ///< every cluster's verdict (--debug)
  double match_time_s = -1.0;  ///< the match clock at the capture (s; < 0: no start cord)
};

/// Where published frames go. Each call returns false when the sink could not write.
class FrameSink {
 public:
  virtual ~FrameSink() = default;
  virtual bool frame(const PublishedFrame& f) = 0;
  /// A cyclic message (STATUS, or MATCH), due at time_s (s).
  virtual bool status(const kp_can_frame& /*status*/, double /*time_s*/) { return true; }
  /// A frame that could not be read.
  virtual bool unreadable(std::uint32_t /*index*/, std::uint32_t /*device_timestamp*/,
                          std::string_view /*error*/) {
    return true;
  }
  /// What it writes to, for messages ("out.jsonl", "can0").
  virtual std::string_view target() const = 0;
};

/// Composes the messages once per frame and fans them out; fixed capacity, no allocation per frame.
class FramePublisher {
 public:
  static constexpr std::size_t kMaxSinks = 4;
  explicit FramePublisher(const CanConfig& cfg) : encoder_(cfg) {}

  /// Adds a sink (at most kMaxSinks; false beyond). It must outlive the publisher.
  bool add(FrameSink& sink);
  /// FRAME and detections of r with info's sequence, latency and flags; false if a sink failed (failed()).
  bool frame(const FrameResult& r, const CanFrameInfo& info, double time_s, std::int64_t latency_us,
             std::optional<std::span<const ClusterVerdict>> verdicts = std::nullopt);
  /// The STATUS message of in, due at time_s.
  bool status(const StatusInputs& in, double time_s);
  /// The MATCH message of in, due at time_s (sent after STATUS, every cycle, when the board has GPIO).
  bool match(const MatchInputs& in, double time_s);
  /// A frame that could not be read (its JSON line says why).
  bool unreadable(std::uint32_t device_timestamp, std::string_view error);

  std::uint32_t base() const { return encoder_.base(); }
  /// The target of the first sink that failed ("" if none did).
  std::string_view failed() const { return failed_; }

 private:
  bool note(bool ok, const FrameSink& s);
  CanEncoder encoder_;
  std::array<kp_can_frame, kMaxCanFramesPerFrame> can_{};
  std::array<FrameSink*, kMaxSinks> sinks_{};
  std::size_t count_ = 0;
  std::uint32_t index_ = 0;
  std::string_view failed_;
};

/// JSON Lines: one object per frame (the replay contract, docs/output.md).
class JsonLinesSink : public FrameSink {
 public:
  JsonLinesSink(LineSink& out, std::string name);
  bool frame(const PublishedFrame& f) override;
  bool unreadable(std::uint32_t index, std::uint32_t device_timestamp, std::string_view error) override;
  std::string_view target() const override { return name_; }

 private:
  bool write();
  LineSink& out_;
  std::string name_;
  fmt::memory_buffer line_;
};

/// A candump -L log of every message, timed as published (the replay's CAN output).
class CandumpSink : public FrameSink {
 public:
  CandumpSink(LineSink& out, std::string name, std::string interface_name = "can0")
      : writer_(out, std::move(interface_name)), name_(std::move(name)) {}
  bool frame(const PublishedFrame& f) override;
  bool status(const kp_can_frame& status, double time_s) override;
  std::string_view target() const override { return name_; }

 private:
  CanLogWriter writer_;
  std::string name_;
};

/// One human-readable line per frame through the logger (info): its detections and times.
class SummarySink : public FrameSink {
 public:
  bool frame(const PublishedFrame& f) override;
  std::string_view target() const override { return "the log"; }

 private:
  fmt::memory_buffer line_;
};

}  // namespace kp
