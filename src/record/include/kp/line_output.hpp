// Text outputs written a whole line at a time (JSON Lines, candump logs): a file that keeps only complete
// lines when the disk fills up, and a bounded hand-over to a writer thread so the loop never waits on a disk.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

namespace kp {

/// Where whole lines of text go.
class LineSink {
 public:
  virtual ~LineSink() = default;
  /// One line, ending in '\n'; false once the output has failed (later lines are not written).
  virtual bool line(std::string_view text) = 0;
};

/// A file (or standard output) written with write(2), a line or a run of lines at a time. On a failure (a
/// full disk, an I/O error) a regular file is cut back to its last complete line, the error is kept, and
/// later writes are refused: what was written stays valid. Blocking: for replay, or behind AsyncLines.
class LineFile : public LineSink {
 public:
  LineFile() = default;
  ~LineFile() override;
  LineFile(const LineFile&) = delete;
  LineFile& operator=(const LineFile&) = delete;

  /// Creates (or truncates) path; false with a message.
  bool open(const std::string& path, std::string& error);
  /// Writes to standard output (not closed).
  void use_stdout();
  bool line(std::string_view text) override { return write(text, {}); }
  /// Writes a then b (lines, the last ending in '\n'), as one write.
  bool write(std::string_view a, std::string_view b);
  /// Closes the file; false with the first error (a failed write, or close's own).
  bool close(std::string& error);

  bool failed() const { return !error_.empty(); }
  const std::string& error() const { return error_; }
  const std::string& name() const { return name_; }

 private:
  void fail(int err, std::uint64_t written_of_this);
  int fd_ = -1;
  bool own_ = false;
  std::string name_, error_;
  std::uint64_t good_bytes_ = 0;  ///< the length of the file's complete lines
  std::string_view pending_a_, pending_b_;
};

/// Lines handed to a writer thread through a byte ring of fixed capacity (allocated once): line() copies and
/// returns at once, never waiting for the disk; a line that does not fit is dropped and counted. The thread
/// writes them, in order, to a LineFile.
class AsyncLines : public LineSink {
 public:
  explicit AsyncLines(LineFile& file, std::size_t capacity_bytes = 4u << 20);
  ~AsyncLines() override;
  AsyncLines(const AsyncLines&) = delete;
  AsyncLines& operator=(const AsyncLines&) = delete;

  /// Starts the writer thread (a background thread: normal scheduling, its signals blocked).
  void start();
  bool line(std::string_view text) override;
  /// Writes what is queued and stops the thread.
  void finish();

  std::uint64_t dropped() const { return dropped_.load(); }
  std::uint64_t written_lines() const { return written_lines_.load(); }

 private:
  void run();
  LineFile& file_;
  std::vector<char> ring_;
  std::uint64_t head_ = 0, tail_ = 0;  ///< bytes appended / written so far (under mu_)
  std::uint64_t queued_lines_ = 0;     ///< lines in the ring (under mu_)
  bool stop_ = false;
  std::mutex mu_;
  std::condition_variable cv_;
  std::thread thread_;
  std::atomic<bool> failed_{false};
  std::atomic<std::uint64_t> dropped_{0}, written_lines_{0};
};

}  // namespace kp
