// The start cord's and the team switch's debounce, and the match clock.
#include "kp/match_clock.hpp"

#include <algorithm>

namespace kp {

bool Debounced::sample(bool raw, std::int64_t now) {
  if (!have_raw_ || raw != raw_) {
    raw_ = raw;
    raw_since_us_ = now;
    have_raw_ = true;
  }
  if ((known_ && raw_ == level_) || now - raw_since_us_ < debounce_us_) return false;
  const bool changed = known_;
  level_ = raw_;
  since_us_ = raw_since_us_;
  known_ = true;
  return changed;
}

void MatchClock::sample(bool cord_in, bool blue, std::int64_t now) {
  team_.sample(blue, now);
  const bool changed = cord_.sample(cord_in, now);
  if (!cord_.known() || started_) return;
  if (cord_.level()) armed_ = true;  // the cord must be seen in before a pull starts the match
  if (armed_ && changed && !cord_.level()) {
    started_ = true;
    start_us_ = cord_.since_us();
    held_blue_ = team_.known() && team_.level();
  }
}

double MatchClock::time_s(std::int64_t t) const {
  if (!started_) return -1.0;
  return std::min(static_cast<double>(t - start_us_) * 1e-6, length_s_);
}

int MatchClock::team() const {
  if (started_) return held_blue_ ? KP_CAN_COLOUR_BLUE : KP_CAN_COLOUR_RED;
  if (!team_.known()) return -1;
  return team_.level() ? KP_CAN_COLOUR_BLUE : KP_CAN_COLOUR_RED;
}

MatchInputs MatchClock::at(std::int64_t now) const {
  MatchInputs m;
  m.cord_in = cord_.known() && cord_.level();
  m.colour = static_cast<std::uint8_t>(std::max(team(), 0));
  m.length_s = length_s_;
  if (started_) {
    m.time_s = std::max(time_s(now), 0.0);
    m.phase = m.time_s >= length_s_ ? KP_CAN_MATCH_OVER : KP_CAN_MATCH_RUNNING;
  }
  return m;
}

}  // namespace kp
