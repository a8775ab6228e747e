// STATUS's counters: frames lost, deadline misses and CAN frames lost since the last RESET_COUNTERS, and
// whether a bus error frame came since the last STATUS.
#pragma once

#include <cstdint>

#include "kp/can_encoder.hpp"
#include "kp/can_transport.hpp"
#include "kp/freenect_source.hpp"

namespace kp {

/// What the loop and its parts count, from the start (never reset: the exit summary reports these).
struct RawCounters {
  std::uint64_t dropped_frames = 0;   ///< device-clock gaps, frames overwritten unprocessed, duplicates
  std::uint64_t deadline_misses = 0;  ///< frames processed later than one period after their arrival
  std::uint64_t can_lost = 0;         ///< CAN frames given up: stale at the next cycle, or a send error
  std::uint64_t error_frames = 0;     ///< bus error frames received
};

/// The raw counters of the source, the loop and the transport. A send the full queue refused is kept and
/// sent later: it is not a frame lost (under back-pressure that is ~1000 refusals a second).
RawCounters raw_counters(const SourceStats& source, std::uint64_t deadline_misses,
                         const CanTransportStats& transport);

/// Reports the counters relative to the last reset (RESET_COUNTERS), so that a reset covers all of them and
/// the totals stay for the exit summary.
class StatusCounters {
 public:
  /// RESET_COUNTERS: counting starts again from now (the bus-error flag is not touched).
  void reset(const RawCounters& now) { base_ = now; }
  /// Sets the counters and the bus-error flag of a STATUS (the flag: an error frame since the last fill).
  void fill(const RawCounters& now, StatusInputs& si);

 private:
  RawCounters base_{};
  std::uint64_t errors_at_last_status_ = 0;
};

}  // namespace kp
