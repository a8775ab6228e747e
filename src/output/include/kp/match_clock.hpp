// The match as the board's inputs time it: the start cord and the team switch debounced, the match clock
// started by the pull of the cord and over after the match length.
#pragma once

#include <cstdint>

#include "kp/can_encoder.hpp"

namespace kp {

/// An input line's level, taken once it was stable for the debounce time (times in us, passed in).
class Debounced {
 public:
  explicit Debounced(std::int64_t debounce_us) : debounce_us_(debounce_us) {}
  /// The raw level at now; true when the debounced level changed with it.
  bool sample(bool raw, std::int64_t now);
  bool level() const { return level_; }
  /// Whether a level has been taken yet (the first one, debounce_us after the first sample).
  bool known() const { return known_; }
  /// When the taken level's raw level began (us): the moment of the change, not of its acceptance.
  std::int64_t since_us() const { return since_us_; }

 private:
  std::int64_t debounce_us_;
  bool level_ = false, known_ = false, raw_ = false, have_raw_ = false;
  std::int64_t raw_since_us_ = 0, since_us_ = 0;
};

/// The match: waiting until the start cord, once seen in its socket, is pulled; running from the moment of
/// the pull (as the line changed, not as the debounce accepted it); over after the match length. The team
/// colour is the switch's until the pull, then held for the match. A firmware started with the cord already
/// out (a restart mid-match) waits: it cannot know when the match began.
class MatchClock {
 public:
  /// length_s: the match (s); debounce_us: of both inputs (us).
  MatchClock(double length_s, std::int64_t debounce_us)
      : length_s_(length_s), cord_(debounce_us), team_(debounce_us) {}
  /// The inputs at now (us): cord_in, and blue (the team switch; false = red).
  void sample(bool cord_in, bool blue, std::int64_t now);
  /// MATCH's contents at now (us).
  MatchInputs at(std::int64_t now) const;
  /// Whether both inputs' levels are taken (a debounce time after the first sample): MATCH waits for it.
  bool known() const { return cord_.known() && team_.known(); }
  /// The team colour in use (KP_CAN_COLOUR_*), or -1 while the switch's level is not known yet.
  int team() const;
  /// The match time at t (s; < 0 before the pull).
  double time_s(std::int64_t t) const;

 private:
  double length_s_;
  Debounced cord_, team_;
  bool armed_ = false, started_ = false, held_blue_ = false;
  std::int64_t start_us_ = 0;
};

}  // namespace kp
