// A progress line for long runs (replays, the bench): count, rate and time left, on standard error when it is
// a terminal, nothing otherwise.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace kp {

/// One progress line, redrawn in place at most ten times a second.
class Progress {
 public:
  /// what: e.g. "replay"; unit: what is counted ("frames"); total: how many there will be (0: unknown).
  /// Shown only when fd is a terminal (and not with force_quiet); otherwise every call does nothing.
  Progress(std::string what, std::string unit, std::uint64_t total, int fd = 2, bool force_quiet = false);
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  ~Progress() { finish(); }

  /// n more done.
  void step(std::uint64_t n = 1);
  /// Draws the last line once more and ends it (called by the destructor too).
  void finish();
  bool shown() const { return shown_; }
  /// The line for done of total after elapsed_s (for the tests): "what 12/40 unit (30 %), 4.0 unit/s, 7 s
  /// left".
  static std::string line(const std::string& what, const std::string& unit, std::uint64_t done,
                          std::uint64_t total, double elapsed_s);

 private:
  void draw();

  std::string what_, unit_;
  std::uint64_t total_ = 0, done_ = 0;
  int fd_ = 2;
  bool shown_ = false, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace kp
