// Line outputs: complete lines only on a full disk, and the writer thread behind a bounded ring.
#include "kp/line_output.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "kp/log.hpp"

namespace kp {

LineFile::~LineFile() {
  if (own_ && fd_ >= 0) ::close(fd_);
}

bool LineFile::open(const std::string& path, std::string& error) {
  name_ = path;
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  own_ = true;
  if (fd_ < 0) {
    error = fmt::format("cannot write {}: {}", path, std::strerror(errno));
    return false;
  }
  return true;
}

void LineFile::use_stdout() {
  fd_ = STDOUT_FILENO;
  own_ = false;
  name_ = "standard output";
}

// Keeps the first error; a regular file is cut back to its complete lines (this write's complete lines kept).
void LineFile::fail(int err, std::uint64_t written_of_this) {
  // the complete lines of what this write got out
  std::uint64_t keep = 0;
  std::uint64_t k = 0;
  for (const std::string_view part : {pending_a_, pending_b_}) {
    for (std::size_t i = 0; i < part.size() && k < written_of_this; ++i, ++k)
      if (part[i] == '\n') keep = k + 1;
  }
  good_bytes_ += keep;
  struct stat st {};
  if (::fstat(fd_, &st) == 0 && S_ISREG(st.st_mode)) (void)!::ftruncate(fd_, static_cast<off_t>(good_bytes_));
  error_ =
      fmt::format("cannot write {}: {} (what it holds ends with a complete line)", name_, std::strerror(err));
}

bool LineFile::write(std::string_view a, std::string_view b) {
  if (fd_ < 0 || failed()) return false;
  pending_a_ = a;
  pending_b_ = b;
  std::uint64_t done = 0;
  const std::uint64_t total = a.size() + b.size();
  while (done < total) {
    iovec iov[2];
    int n = 0;
    if (done < a.size()) iov[n++] = {const_cast<char*>(a.data() + done), a.size() - done};
    const std::uint64_t in_b = done > a.size() ? done - a.size() : 0;
    if (!b.empty() && in_b < b.size()) iov[n++] = {const_cast<char*>(b.data() + in_b), b.size() - in_b};
    const ssize_t w = ::writev(fd_, iov, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      fail(w < 0 ? errno : ENOSPC, done);
      return false;
    }
    done += static_cast<std::uint64_t>(w);
  }
  good_bytes_ += total;
  return true;
}

bool LineFile::close(std::string& error) {
  if (own_ && fd_ >= 0 && ::close(fd_) != 0 && !failed())
    error_ = fmt::format("cannot write {}: {}", name_, std::strerror(errno));
  fd_ = -1;
  error = error_;
  return !failed();
}

AsyncLines::AsyncLines(LineFile& file, std::size_t capacity_bytes) : file_(file), ring_(capacity_bytes) {}

AsyncLines::~AsyncLines() {
  finish();
}

void AsyncLines::start() {
  thread_ = std::thread([this] {
    become_background_thread();
    run();
  });
}

bool AsyncLines::line(std::string_view text) {
  if (failed_.load()) return false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    const std::size_t cap = ring_.size();
    if (text.size() > cap - (head_ - tail_)) {
      dropped_.fetch_add(1);
      return true;  // (a drop is counted, not an error of the output)
    }
    const std::size_t at = head_ % cap, first = std::min(text.size(), cap - at);
    std::memcpy(ring_.data() + at, text.data(), first);
    std::memcpy(ring_.data(), text.data() + first, text.size() - first);
    head_ += text.size();
    ++queued_lines_;
  }
  cv_.notify_one();
  return true;
}

// Writes what the ring holds, in at most two pieces per wake-up (the ring's wrap), outside the mutex.
void AsyncLines::run() {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    cv_.wait(lock, [this] { return stop_ || head_ != tail_; });
    if (head_ == tail_) return;  // stopping, and all written
    const std::size_t cap = ring_.size(), at = tail_ % cap;
    const std::uint64_t n = head_ - tail_, lines = queued_lines_;
    const std::size_t first = static_cast<std::size_t>(std::min<std::uint64_t>(n, cap - at));
    lock.unlock();
    const bool ok =
        file_.write({ring_.data() + at, first}, {ring_.data(), static_cast<std::size_t>(n - first)});
    lock.lock();
    tail_ += n;
    queued_lines_ -= lines;
    if (ok) {
      written_lines_.fetch_add(lines);
    } else {
      failed_.store(true);
    }
  }
}

void AsyncLines::finish() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_one();
  if (thread_.joinable()) thread_.join();
}

}  // namespace kp
