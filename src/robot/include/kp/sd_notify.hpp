// The systemd notify protocol (READY=1, WATCHDOG=1, STATUS=, STOPPING=1) over NOTIFY_SOCKET, without
// libsystemd.
#pragma once

#include <cstdint>
#include <string_view>

namespace kp {

/// Sends to $NOTIFY_SOCKET if set; never blocks. The watchdog period comes from $WATCHDOG_USEC.
class SdNotifier {
 public:
  SdNotifier();
  ~SdNotifier();
  SdNotifier(const SdNotifier&) = delete;
  SdNotifier& operator=(const SdNotifier&) = delete;

  bool active() const { return fd_ >= 0; }
  /// Sends one message ("READY=1", "STATUS=...", ...); false if not active or the send failed.
  bool send(std::string_view message);
  /// Sends WATCHDOG=1 when half the watchdog period has passed since the last one (now in us, steady clock).
  void watchdog(std::int64_t now_us);

 private:
  int fd_ = -1;
  std::int64_t watchdog_half_us_ = 0;
  std::int64_t last_watchdog_us_ = 0;
};

}  // namespace kp
