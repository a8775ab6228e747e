// sd_notify: one AF_UNIX datagram per message to $NOTIFY_SOCKET (abstract names start with '@').
#include "kp/sd_notify.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <string>

namespace kp {

SdNotifier::SdNotifier() {
  const char* path = std::getenv("NOTIFY_SOCKET");
  if (!path || !*path || std::strlen(path) >= sizeof(sockaddr_un::sun_path)) return;
  fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd_ < 0) return;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path, std::strlen(path));
  if (addr.sun_path[0] == '@') addr.sun_path[0] = '\0';
  const auto len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + std::strlen(path));
  if (::connect(fd_, reinterpret_cast<sockaddr*>(&addr), len) < 0) {
    ::close(fd_);
    fd_ = -1;
    return;
  }
  if (const char* w = std::getenv("WATCHDOG_USEC")) watchdog_half_us_ = std::atoll(w) / 2;
}

SdNotifier::~SdNotifier() {
  if (fd_ >= 0) ::close(fd_);
}

bool SdNotifier::send(std::string_view message) {
  if (fd_ < 0) return false;
  return ::send(fd_, message.data(), message.size(), MSG_NOSIGNAL | MSG_DONTWAIT) ==
         static_cast<ssize_t>(message.size());
}

void SdNotifier::watchdog(std::int64_t now_us) {
  if (fd_ < 0 || watchdog_half_us_ <= 0 || now_us - last_watchdog_us_ < watchdog_half_us_) return;
  last_watchdog_us_ = now_us;
  send("WATCHDOG=1");
}

}  // namespace kp
