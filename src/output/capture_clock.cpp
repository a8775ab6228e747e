// Exposure times from device timestamps placed on the host clock by the least recent arrival delay.
#include "kp/capture_clock.hpp"

#include <algorithm>

namespace kp {

std::int64_t CaptureClock::exposure_us(std::uint32_t device_timestamp, std::int64_t arrival_us) {
  if (have_) {
    ticks_ += static_cast<std::int32_t>(device_timestamp - last_ts_);  // (wraps every 71.6 s)
  } else {
    ticks_ = device_timestamp;
  }
  have_ = true;
  last_ts_ = device_timestamp;
  const std::int64_t device_us = ticks_ / 60;
  const std::int64_t offset = arrival_us - device_us;
  const std::int64_t best =
      count_ > 0 ? *std::min_element(offsets_.begin(), offsets_.begin() + count_) : offset;
  if (count_ > 0 && (offset < best - kResyncUs || offset > best + kResyncUs))
    count_ = next_ = 0;  // a new clock
  offsets_[static_cast<std::size_t>(next_)] = offset;
  next_ = (next_ + 1) % kWindow;
  count_ = std::min(count_ + 1, kWindow);
  const std::int64_t least = *std::min_element(offsets_.begin(), offsets_.begin() + count_);
  return device_us + least - lag_us_;
}

}  // namespace kp
