// The capture's and the loop's clock behind one interface: the steady clock, or a virtual one in the tests.
#pragma once

#include <cstdint>

namespace kp {

/// A monotonic clock (us).
class Clock {
 public:
  virtual ~Clock() = default;
  /// Now (us).
  virtual std::int64_t now_us() = 0;
  /// Returns at t_us, or at once if that has passed.
  virtual void sleep_until(std::int64_t t_us) = 0;
};

/// std::chrono::steady_clock: the clock of the robot's loop, its capture thread and SocketCAN's receive
/// times.
class SteadyClock final : public Clock {
 public:
  std::int64_t now_us() override;
  void sleep_until(std::int64_t t_us) override;
};

/// The process's steady clock.
SteadyClock& steady_clock();

/// The system clock less c, now (us): added to a time of c it gives the system time recordings are stamped
/// with (fakenect's file names, a candump log).
std::int64_t system_offset_us(Clock& c);

}  // namespace kp
