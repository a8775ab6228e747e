// The CAN bus as a frame sink: STATUS and each frame's messages through the paced transmit queue.
#pragma once

#include <string>
#include <string_view>

#include "kp/can_transport.hpp"
#include "kp/publisher.hpp"

namespace kp {

/// Hands published messages to a TxQueue (SocketCAN, or a candump log written as if sent); never blocks.
class CanBusSink : public FrameSink {
 public:
  CanBusSink(TxQueue& tx, std::string name) : tx_(tx), name_(std::move(name)) {}
  /// The previous frame's messages first, as far as the controller takes them, then this frame's.
  bool frame(const PublishedFrame& f) override {
    tx_.flush();
    tx_.set_frame(f.can.data(), f.can.size(), f.latency_us);
    tx_.pump();
    return true;
  }
  /// The status goes ahead of everything queued.
  bool status(const kp_can_frame& status, double /*time_s*/) override {
    tx_.set_status(status);
    tx_.pump();
    return true;
  }
  std::string_view target() const override { return name_; }

 private:
  TxQueue& tx_;
  std::string name_;
};

}  // namespace kp
