// The fixed-rate loop of `run`: frames processed as they arrive (the newest wins), STATUS on a timer even
// when frames stop, deadline misses counted; it waits on nothing but the source's bounded wait for a frame.
#pragma once

#include <csignal>
#include <cstdint>
#include <limits>
#include <optional>

#include "kp/can_input.hpp"
#include "kp/can_log.hpp"
#include "kp/can_transport.hpp"
#include "kp/capture_clock.hpp"
#include "kp/clock.hpp"
#include "kp/config.hpp"
#include "kp/dump_recorder.hpp"
#include "kp/freenect_source.hpp"
#include "kp/gpio_lines.hpp"
#include "kp/match_clock.hpp"
#include "kp/pipeline.hpp"
#include "kp/publisher.hpp"
#include "kp/run_loop.hpp"
#include "kp/sd_notify.hpp"
#include "kp/status_counters.hpp"

namespace kp {

/// What the loop reads from and writes to besides the publisher's sinks.
struct LoopIo {
  FreenectSource& source;
  Clock& clock;                 ///< the source's clock
  CanTransport* bus = nullptr;  ///< POSE and COMMAND come from it; its counters go on STATUS (none: no bus)
  TxQueue* tx = nullptr;        ///< the bus's paced queue (pumped between frames)
  GpioLines* gpio = nullptr;    ///< start cord, team switch, status LED (none: no MATCH, no LED)
  const volatile std::sig_atomic_t* stop = nullptr;  ///< set by a signal: the loop ends
  DumpRecorder* recorder = nullptr;  ///< `run --record`: every processed frame also goes to this dump
  LineSink* bus_log = nullptr;       ///< ... and every CAN frame received to this candump -L log
};

/// The loop's totals.
struct LoopTotals {
  std::uint64_t processed = 0;        ///< frames processed
  std::uint64_t deadline_misses = 0;  ///< frames processed later than a period after their arrival
  std::uint64_t statuses = 0;         ///< STATUS messages published
};

/// One run of the loop: its clock, counters and the state the next STATUS reports.
class LiveLoop {
 public:
  /// o: rate_hz, tx_tick_us, max_frames and the loop thread's fifo_priority and cpu, resolved (no -1s).
  LiveLoop(const Config& cfg, const RunOptions& o, std::optional<Pose2D> pose, FramePublisher& pub,
           LoopIo io);

  /// Runs until the stop flag, max_frames, the end of a dump, or the clock passes until_us.
  void run(std::int64_t until_us = std::numeric_limits<std::int64_t>::max());
  /// Lets the last frame's messages out, then a last STATUS (enabled 0, sensor stopped: the bus learns of
  /// the stop from it, not from silence), stops the capture (within 0.8 s) and logs the totals. False if the
  /// capture thread did not stop in time.
  bool finish();
  LoopTotals totals() const { return {processed_, misses_, statuses_}; }

 private:
  void receive();
  bool process(const SourceFrame& f);
  StatusInputs status_inputs(std::int64_t now);
  void status_tick(std::int64_t now);
  void drain();
  void board_tick(std::int64_t now, const StatusInputs& si);
  bool stopping() const { return io_.stop && *io_.stop; }
  /// A time of the loop's clock on the system clock, as recordings stamp files and frames (s).
  double wall_s(std::int64_t t_us) const { return static_cast<double>(t_us + wall_offset_us_) * 1e-6; }

  const Config& cfg_;
  const RunOptions& o_;
  std::optional<Pose2D> pose_;
  FramePublisher& pub_;
  LoopIo io_;
  Pipeline pipeline_;
  CanInput can_in_;
  CaptureClock capture_clock_;
  std::optional<CanLogWriter> bus_log_;  ///< io.bus_log's writer
  std::int64_t wall_offset_us_ = 0;      ///< the system clock less the loop's: a recording's host times (us)
  SdNotifier notify_;
  std::int64_t period_us_ = 0, t_start_ = 0, next_status_ = 0, next_pump_ = 0, last_rate_t_ = 0;
  std::uint64_t processed_ = 0, misses_ = 0, last_processed_ = 0, statuses_ = 0;
  std::uint16_t last_latency_100us_ = 0;
  StatusCounters counters_;
  std::optional<MatchClock> match_;      ///< with a start cord or a team switch
  std::int64_t last_bus_error_us_ = -1;  ///< the last STATUS with the bus-error flag (us; -1: none)
  double rate_hz_ = 0.0;
  bool floor_fitted_ = false, pose_used_ = false, blind_ = false;
  bool accel_in_use_ = false;  ///< the last frame's accelerometer read (not zero) and the mode uses it
  double pitch_in_use_ = 0.0;  ///< the pitch the last frame was aimed with (degrees)
};

}  // namespace kp
