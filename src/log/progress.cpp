// The progress line: carriage return, the text, erase to the end of the line; a newline when finished.
#include "kp/progress.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <cmath>

namespace kp {

Progress::Progress(std::string what, std::string unit, std::uint64_t total, int fd, bool force_quiet)
    : what_(std::move(what)),
      unit_(std::move(unit)),
      total_(total),
      fd_(fd),
      shown_(!force_quiet && ::isatty(fd) == 1),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

std::string Progress::line(const std::string& what, const std::string& unit, std::uint64_t done,
                           std::uint64_t total, double elapsed_s) {
  const double rate = elapsed_s > 0.0 ? static_cast<double>(done) / elapsed_s : 0.0;
  std::string s = total > 0 ? fmt::format("{} {}/{} {} ({:.0f} %)", what, done, total, unit,
                                          100.0 * static_cast<double>(done) / static_cast<double>(total))
                            : fmt::format("{} {} {}", what, done, unit);
  s += fmt::format(", {:.1f} {}/s", rate, unit);
  if (total > 0 && done < total && rate > 0.0) {
    const auto left = static_cast<long>(std::lround(static_cast<double>(total - done) / rate));
    s +=
        left >= 60 ? fmt::format(", {}:{:02d} left", left / 60, left % 60) : fmt::format(", {} s left", left);
  }
  return s;
}

void Progress::draw() {
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const std::string text = fmt::format("\r{}\033[K", line(what_, unit_, done_, total_, elapsed));
  for (std::size_t off = 0;
       off < text.size();) {  // (a short write to a terminal is finished, an error ends it)
    const ssize_t w = ::write(fd_, text.data() + off, text.size() - off);
    if (w <= 0) return;
    off += static_cast<std::size_t>(w);
  }
}

void Progress::step(std::uint64_t n) {
  done_ += n;
  if (!shown_) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_draw_ < std::chrono::milliseconds(100) && done_ != total_) return;
  last_draw_ = now;
  draw();
}

void Progress::finish() {
  if (!shown_ || finished_) return;
  finished_ = true;
  draw();
  if (::write(fd_, "\n", 1) != 1) return;
}

}  // namespace kp
