// Records frames into a fakenect dump behind a bounded queue: the caller never waits for the disk, a frame
// that finds the queue full is dropped and counted, and the dump is valid at every moment.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "kp/dump_writer.hpp"

namespace kp {

/// A recording's counters.
struct RecorderStats {
  std::uint64_t queued = 0;   ///< frames handed over (frames)
  std::uint64_t written = 0;  ///< frames on the disk, depth and accelerometer files complete (frames)
  std::uint64_t dropped = 0;  ///< frames that found the queue full: the disk did not keep up (frames)
  std::uint64_t lost = 0;     ///< frames queued but not written: the disk failed or filled (frames)
  std::uint64_t bytes = 0;    ///< written (bytes)
};

/// The bytes one frame takes on the disk: its depth file, its accelerometer file and their INDEX lines.
inline constexpr std::uint64_t kRecordedFrameBytes = kDepthFileBytes + kAccelFileBytes + 100;

/// Whether a directory can take a recording: absent or empty, and on a file system with room for `frames`
/// frames (kRecordedFrameBytes each); false with a message.
bool check_record_target(const std::string& dir, std::uint64_t frames, std::string& error);

/// A writer thread behind `slots` frame buffers (allocated once; 614 kB each).
class DumpRecorder {
 public:
  explicit DumpRecorder(std::size_t slots = 32);
  ~DumpRecorder();
  DumpRecorder(const DumpRecorder&) = delete;
  DumpRecorder& operator=(const DumpRecorder&) = delete;

  /// Creates the dump (INDEX.txt written as it goes) and starts the writer (with start; else start() does,
  /// and until then push() only fills the buffers); false with a message.
  bool open(const std::string& dir, std::string& error, bool start = true);
  /// Starts the writer of a dump opened without it.
  void start();
  /// Copies one frame into a free slot and returns at once; false if none was free (dropped) or the writer
  /// has stopped on an error (failed()).
  bool push(const std::uint16_t* raw, double host_time_s, std::uint32_t device_timestamp,
            const std::optional<AccelSample>& accel);
  /// Writes what the queue holds, stops the writer and completes the dump; false with the first error.
  bool finish(std::string& error);
  /// True once a write failed (a full disk): later frames are not written, the dump stays valid.
  bool failed() const { return failed_.load(); }
  RecorderStats stats() const;

 private:
  struct Slot {
    std::vector<std::uint16_t> raw;
    double host_time_s = 0.0;
    std::uint32_t device_timestamp = 0;
    std::optional<AccelSample> accel;
  };
  void run();

  DumpWriter writer_;
  std::vector<Slot> slots_;
  std::size_t head_ = 0, count_ = 0;  ///< the oldest queued slot, and how many are queued
  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  bool open_ = false;  ///< between open() and finish()
  std::atomic<bool> failed_{false};
  std::string error_;
  RecorderStats stats_;
  std::thread thread_;
};

}  // namespace kp
