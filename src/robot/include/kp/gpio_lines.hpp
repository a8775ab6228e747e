// The board's GPIO lines (start cord, team switch, status LED) behind one small interface: libgpiod 1.6, or a
// fake in the tests.
#pragma once

#include <memory>
#include <string>

#include "kp/config.hpp"

namespace kp {

/// The lines the firmware uses; every call is one ioctl at most and never waits.
class GpioLines {
 public:
  virtual ~GpioLines() = default;
  /// Whether the board has a start cord / a team switch / a status LED line.
  virtual bool has_cord() const = 0;
  virtual bool has_team() const = 0;
  virtual bool has_led() const = 0;
  /// The inputs' levels, active-low already applied: the cord is in, the switch says blue. False if a read
  /// failed (the values are then unchanged).
  virtual bool read(bool& cord_in, bool& blue) = 0;
  /// Lights the LED or puts it out (a failed write is counted, not waited on).
  virtual void set_led(bool on) = 0;
  /// Reads and writes that failed.
  virtual unsigned errors() const = 0;
};

/// Opens the lines the config names, through libgpiod 1.6 (found by name, on gpio.chip or on every chip);
/// nullptr with a message if a named line is missing or busy. A config that names no line gives a
/// GpioLines with none.
std::unique_ptr<GpioLines> open_gpio(const GpioConfig& cfg, std::string& error);

}  // namespace kp
