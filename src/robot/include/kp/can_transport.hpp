// CAN transports behind one interface: SocketCAN (CAN_RAW, non-blocking) and a candump -L log writer.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

#include "kinect_perception_can.h"
#include "kp/can_log.hpp"
#include "kp/clock.hpp"

namespace kp {

/// Counters of a transport.
struct CanTransportStats {
  std::uint32_t sent = 0;          ///< frames handed to the bus
  std::uint32_t queue_full = 0;    ///< sends refused because the transmit queue was full (kept for later)
  std::uint32_t dropped = 0;       ///< frames given up (stale at the next cycle, or a send error)
  std::uint32_t received = 0;      ///< data frames received
  std::uint32_t error_frames = 0;  ///< error frames received
  std::uint32_t bus_off = 0;       ///< bus-off error frames received
  std::uint32_t link_losses = 0;   ///< the interface went down or away (ENETDOWN, ENODEV, ENXIO)
  std::uint32_t reopens = 0;       ///< the socket opened again after a loss
};

/// The result of one send.
enum class SendResult { kSent, kQueueFull, kError };

/// A CAN bus as the firmware sees it.
class CanTransport {
 public:
  virtual ~CanTransport() = default;
  /// Never blocks.
  virtual SendResult send(const kp_can_frame& f) = 0;
  /// Never blocks: true with a data frame and its receive time (steady clock, us) if one was waiting. Error
  /// frames are counted, not returned.
  virtual bool receive(kp_can_frame& f, std::int64_t& receive_us) = 0;
  const CanTransportStats& stats() const { return stats_; }
  CanTransportStats& stats() { return stats_; }

 protected:
  CanTransportStats stats_;
};

/// When to try again after a failure: the shortest wait, doubling up to the longest; times passed in (steady
/// clock, us).
class Backoff {
 public:
  Backoff(std::int64_t min_us, std::int64_t max_us) : min_us_(min_us), max_us_(max_us), wait_us_(min_us) {}
  /// Whether a try is due at now.
  bool due(std::int64_t now) const { return now >= next_us_; }
  /// A try failed at now: the next is due one (doubled) wait later.
  void failed(std::int64_t now) {
    next_us_ = now + wait_us_;
    wait_us_ = wait_us_ * 2 > max_us_ ? max_us_ : wait_us_ * 2;
  }
  /// Succeeded (or lost again after a success): the next failure waits the shortest time again.
  void reset() {
    wait_us_ = min_us_;
    next_us_ = 0;
  }
  std::int64_t wait_us() const { return wait_us_; }

 private:
  std::int64_t min_us_, max_us_, wait_us_, next_us_ = 0;
};

/// SocketCAN on an interface (can0, vcan0); receives only the ids given, plus error frames. When the
/// interface goes down or away (ip link set down, a USB adapter unplugged: ENETDOWN, ENODEV, ENXIO) the
/// socket is closed and opened again by name, with back-off, once the interface is up: a re-added interface
/// has a new index. Until then sends are dropped and counted; nothing blocks.
class SocketCanTransport : public CanTransport {
 public:
  ~SocketCanTransport() override;
  /// Opens and binds; false with a message (no AF_CAN in the kernel, no such interface, ...). An interface
  /// that is there but down is opened once it is up (true, with a warning).
  bool open(const std::string& interface_name, std::uint32_t base_id, std::string& error);
  SendResult send(const kp_can_frame& f) override;
  bool receive(kp_can_frame& f, std::int64_t& receive_us) override;
  int fd() const { return fd_; }
  /// Whether the socket is open (false between a loss and the reopen).
  bool up() const { return fd_ >= 0; }

 private:
  bool open_socket(std::string& error, bool& down);
  void lose(int err);
  bool reopen_if_due();

  int fd_ = -1;
  std::string name_;
  std::uint32_t base_ = 0;
  // 50 ms doubling to 0.5 s: a try is a socket and two ioctls, and detections must be back within a second
  Backoff backoff_{50000, 500000};
};

/// Writes what would be sent as a candump -L log; receives nothing.
class LogCanTransport : public CanTransport {
 public:
  LogCanTransport(LineSink& out, std::string interface_name) : writer_(out, std::move(interface_name)) {}
  SendResult send(const kp_can_frame& f) override;
  bool receive(kp_can_frame&, std::int64_t&) override { return false; }

 private:
  CanLogWriter writer_;
};

/// Paced, prioritised sending: the status first, then the newest frame's messages in order, at most `burst`
/// per pump() (a small controller queue, e.g. an MCP2515's 10 frames, never overflows); a full queue keeps
/// the frame for the next pump; messages of a frame still unsent when the next frame's arrive are dropped and
/// counted. Fixed capacity, no allocation.
class TxQueue {
 public:
  static constexpr std::size_t kCapacity = 2 + 3 * KP_CAN_MAX_DETECTIONS;
  /// frame_id: the FRAME message's id (base + KP_CAN_FRAME), whose latency is stamped when it is sent, on
  /// clock (the loop's).
  TxQueue(CanTransport& t, int burst, std::uint32_t frame_id = KP_CAN_DEFAULT_BASE_ID + KP_CAN_FRAME,
          Clock& clock = steady_clock())
      : t_(t), burst_(burst < 1 ? 1 : static_cast<std::size_t>(burst)), frame_id_(frame_id), clock_(clock) {}

  /// Replaces the queued frame messages (older unsent ones are dropped and counted). latency_us: the time
  /// from the frame's capture to now (us); when FRAME actually goes out its latency field is set to that plus
  /// the time it waited here (frames held by pacing, a full queue or a lost interface do not look fresh).
  void set_frame(const kp_can_frame* frames, std::size_t n, std::int64_t latency_us = -1);
  /// Queues a cyclic message (STATUS, MATCH) ahead of the frame's, lowest id first, replacing an unsent
  /// older one of the same id (counted as dropped).
  void set_status(const kp_can_frame& f);
  /// Sends up to burst frames; returns how many are still waiting.
  std::size_t pump();
  /// Sends what the controller takes now, beyond the pacing (before the next frame replaces the rest).
  void flush() {
    std::size_t left = pump();
    for (std::size_t k = 0; k < kCapacity && left > 0; ++k) {
      const std::size_t before = left;
      left = pump();
      if (left == before) break;  // the queue is full: what is left goes stale
    }
  }
  bool empty() const { return cyclic_count_ == 0 && head_ == count_; }
  std::uint32_t stale_dropped() const { return stale_dropped_; }

 private:
  CanTransport& t_;
  std::size_t burst_;
  std::uint32_t frame_id_;
  Clock& clock_;
  std::int64_t captured_us_ = -1;  ///< the queued frame's capture time (steady clock, us; -1: unknown)
  kp_can_frame frames_[kCapacity]{};
  std::size_t head_ = 0, count_ = 0;
  static constexpr std::size_t kCyclic = 2;  ///< STATUS and MATCH
  kp_can_frame cyclic_[kCyclic]{};           ///< waiting cyclic messages, lowest id first
  std::size_t cyclic_count_ = 0;
  std::uint32_t stale_dropped_ = 0;
};

}  // namespace kp
