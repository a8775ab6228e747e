// The steady clock (CLOCK_MONOTONIC on Linux, the clock of SocketCAN's receive times too).
#include "kp/clock.hpp"

#include <chrono>
#include <thread>

namespace kp {

std::int64_t SteadyClock::now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

void SteadyClock::sleep_until(std::int64_t t_us) {
  const std::int64_t wait = t_us - now_us();
  if (wait > 0) std::this_thread::sleep_for(std::chrono::microseconds(wait));
}

SteadyClock& steady_clock() {
  static SteadyClock clock;
  return clock;
}

std::int64_t system_offset_us(Clock& c) {
  using namespace std::chrono;
  return duration_cast<microseconds>(system_clock::now().time_since_epoch()).count() - c.now_us();
}

}  // namespace kp
