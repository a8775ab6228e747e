// The recorder's queue and writer thread, and the checks before a recording starts.
#include "kp/dump_recorder.hpp"

#include <fmt/format.h>
#include <sys/statvfs.h>

#include <algorithm>
#include <cstring>
#include <filesystem>

namespace kp {

namespace fs = std::filesystem;

bool check_record_target(const std::string& dir, std::uint64_t frames, std::string& error) {
  std::error_code ec;
  if (fs::exists(dir, ec) && (!fs::is_directory(dir, ec) || !fs::is_empty(dir, ec))) {
    error = fmt::format("record: {} exists and is not an empty directory: choose a new one", dir);
    return false;
  }
  // the file system it will be on: its own if it exists, else its parent's
  const fs::path p = fs::absolute(dir, ec);
  const std::string on = fs::exists(p, ec) ? p.string() : p.parent_path().string();
  struct statvfs st {};
  if (::statvfs(on.c_str(), &st) != 0) {
    error = fmt::format("record: cannot see the free space of {}: {}", on, std::strerror(errno));
    return false;
  }
  const std::uint64_t free_bytes = static_cast<std::uint64_t>(st.f_bavail) * st.f_frsize;
  const std::uint64_t need = frames * kRecordedFrameBytes;
  if (free_bytes < need) {
    error = fmt::format("record: {} has {:.1f} MB free, {} frames need {:.1f} MB", on, free_bytes / 1e6,
                        frames, need / 1e6);
    return false;
  }
  return true;
}

DumpRecorder::DumpRecorder(std::size_t slots) : slots_(std::max<std::size_t>(slots, 1)) {
  for (Slot& s : slots_) s.raw.resize(640u * 480u);
}

DumpRecorder::~DumpRecorder() {
  std::string ignored;
  finish(ignored);
}

bool DumpRecorder::open(const std::string& dir, std::string& error, bool start_writer) {
  if (!writer_.open(dir, error, true)) return false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    open_ = true;
  }
  if (start_writer) start();
  return true;
}

void DumpRecorder::start() {
  if (!thread_.joinable()) thread_ = std::thread([this] { run(); });
}

bool DumpRecorder::push(const std::uint16_t* raw, double host_time_s, std::uint32_t device_timestamp,
                        const std::optional<AccelSample>& accel) {
  std::lock_guard<std::mutex> lock(mu_);
  if (failed_.load() || stop_ || !open_) return false;
  if (count_ == slots_.size()) {
    ++stats_.dropped;
    return false;
  }
  Slot& s = slots_[(head_ + count_) % slots_.size()];
  std::memcpy(s.raw.data(), raw, s.raw.size() * sizeof(std::uint16_t));
  s.host_time_s = host_time_s;
  s.device_timestamp = device_timestamp;
  s.accel = accel;
  ++count_;
  ++stats_.queued;
  cv_.notify_one();
  return true;
}

// The writer: the oldest slot written while the others fill (the slot stays taken until it is on the disk).
void DumpRecorder::run() {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    cv_.wait(lock, [this] { return count_ > 0 || stop_; });
    if (count_ == 0) return;
    Slot& s = slots_[head_];
    lock.unlock();
    std::string err;
    bool ok = !failed_.load() && writer_.write_depth(s.raw.data(), s.host_time_s, s.device_timestamp, err);
    if (ok && s.accel) ok = writer_.write_accel(*s.accel, s.host_time_s + 0.0001, s.device_timestamp, err);
    lock.lock();
    if (ok) {
      ++stats_.written;
      stats_.bytes += kDepthFileBytes + (s.accel ? kAccelFileBytes : 0);
    } else {
      ++stats_.lost;
      if (!failed_.exchange(true)) error_ = err.empty() ? "record: the writer stopped" : err;
    }
    head_ = (head_ + 1) % slots_.size();
    --count_;
  }
}

bool DumpRecorder::finish(std::string& error) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!open_) {
      error = error_;
      return error_.empty();
    }
  }
  start();  // (a writer never started writes what the buffers hold now)
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
    open_ = false;
  }
  cv_.notify_one();
  thread_.join();
  std::string err;
  if (!writer_.close(err) && error_.empty()) error_ = err;
  error = error_;
  return error_.empty();
}

RecorderStats DumpRecorder::stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  return stats_;
}

}  // namespace kp
