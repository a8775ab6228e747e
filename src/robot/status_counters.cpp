// STATUS's counters relative to the last RESET_COUNTERS.
#include "kp/status_counters.hpp"

namespace kp {

RawCounters raw_counters(const SourceStats& source, std::uint64_t deadline_misses,
                         const CanTransportStats& transport) {
  RawCounters c;
  c.dropped_frames = source.dropped + source.skipped + source.duplicates;
  c.deadline_misses = deadline_misses;
  c.can_lost = transport.dropped;
  c.error_frames = transport.error_frames;
  return c;
}

void StatusCounters::fill(const RawCounters& now, StatusInputs& si) {
  si.dropped_frames = now.dropped_frames - base_.dropped_frames;
  si.deadline_misses = now.deadline_misses - base_.deadline_misses;
  si.can_errors = (now.can_lost - base_.can_lost) + (now.error_frames - base_.error_frames);
  si.bus_error = now.error_frames != errors_at_last_status_;
  errors_at_last_status_ = now.error_frames;
}

}  // namespace kp
