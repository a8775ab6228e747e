// SocketCAN CAN_RAW transport (non-blocking, receive filters, error frames, kernel receive timestamps) and
// the candump log transport.
#include "kp/can_transport.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <spdlog/spdlog.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

namespace kp {

namespace {

double wall_s() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

// An errno that means the interface is down or gone.
bool interface_lost(int e) {
  return e == ENETDOWN || e == ENODEV || e == ENXIO;
}

}  // namespace

SocketCanTransport::~SocketCanTransport() {
  if (fd_ >= 0) ::close(fd_);
}

bool SocketCanTransport::open(const std::string& name, std::uint32_t base_id, std::string& error) {
  name_ = name;
  base_ = base_id;
  bool down = false;
  if (open_socket(error, down)) return true;
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (!down) return false;
  // there but down (networkd may bring it up after the firmware starts): run, and open it once it is up
  spdlog::warn("{}: opening it once it is up", error);
  backoff_.failed(steady_clock().now_us());
  return true;
}

// Closes the socket after a loss; sends are dropped until reopen_if_due() opens it again.
void SocketCanTransport::lose(int err) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  ++stats_.link_losses;
  backoff_.reset();
  backoff_.failed(steady_clock().now_us());
  spdlog::warn("CAN interface {} lost ({}): reopening it with back-off", name_, std::strerror(err));
}

// Opens the socket again when the back-off allows and the interface is up; true if it is open.
bool SocketCanTransport::reopen_if_due() {
  if (fd_ >= 0) return true;
  const std::int64_t now = steady_clock().now_us();
  if (!backoff_.due(now)) return false;
  std::string error;
  bool down = false;
  if (!open_socket(error, down)) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    backoff_.failed(now);
    spdlog::debug("{} (next try in {} ms)", error, backoff_.wait_us() / 1000);
    return false;
  }
  backoff_.reset();
  ++stats_.reopens;
  spdlog::info("CAN interface {} is back: sending again", name_);
  return true;
}

bool SocketCanTransport::open_socket(std::string& error, bool& down) {
  const std::string& name = name_;
  const std::uint32_t base_id = base_;
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) {
    error = fmt::format("SocketCAN: socket(PF_CAN): {}{}", std::strerror(errno),
                        errno == EAFNOSUPPORT ? " (this kernel has no CAN support)" : "");
    return false;
  }
  ifreq ifr{};
  if (name.size() >= sizeof ifr.ifr_name) {
    error = fmt::format("SocketCAN: interface name '{}' too long", name);
    return false;
  }
  std::memcpy(ifr.ifr_name, name.c_str(), name.size() + 1);
  if (::ioctl(fd_, SIOCGIFINDEX, &ifr) < 0) {
    error = fmt::format("SocketCAN: no interface {}: {}", name, std::strerror(errno));
    return false;
  }
  const int index = ifr.ifr_ifindex;
  if (::ioctl(fd_, SIOCGIFFLAGS, &ifr) < 0 || !(ifr.ifr_flags & IFF_UP)) {
    error = fmt::format("SocketCAN: interface {} is down (ip link set {} up)", name, name);
    down = true;
    return false;
  }
  // only what the motion controller sends us, plus every error frame
  const can_filter filters[2] = {
      {(base_id + KP_CAN_COMMAND) & CAN_SFF_MASK, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG},
      {(base_id + KP_CAN_POSE) & CAN_SFF_MASK, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG}};
  const can_err_mask_t err_mask = CAN_ERR_MASK;
  const int one = 1;
  if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, filters, sizeof filters) < 0 ||
      ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0 ||
      ::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMP, &one, sizeof one) < 0) {
    error = fmt::format("SocketCAN: setsockopt: {}", std::strerror(errno));
    return false;
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = index;
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
    error = fmt::format("SocketCAN: bind to {}: {}", name, std::strerror(errno));
    return false;
  }
  return true;
}

SendResult SocketCanTransport::send(const kp_can_frame& f) {
  if (!reopen_if_due()) {
    ++stats_.dropped;  // the interface is down or gone: the frame is lost, and counted
    return SendResult::kError;
  }
  can_frame cf{};
  cf.can_id = f.id & CAN_SFF_MASK;
  cf.can_dlc = f.dlc > 8 ? 8 : f.dlc;
  std::memcpy(cf.data, f.data, cf.can_dlc);
  const ssize_t n = ::write(fd_, &cf, sizeof cf);
  if (n == static_cast<ssize_t>(sizeof cf)) {
    ++stats_.sent;
    return SendResult::kSent;
  }
  if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
    ++stats_.queue_full;
    return SendResult::kQueueFull;
  }
  if (n < 0 && interface_lost(errno)) lose(errno);
  ++stats_.dropped;  // bus down, interface gone: the caller keeps going
  return SendResult::kError;
}

bool SocketCanTransport::receive(kp_can_frame& f, std::int64_t& receive_us) {
  if (!reopen_if_due()) return false;
  for (;;) {
    can_frame cf{};
    iovec iov{&cf, sizeof cf};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timeval))];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0 && interface_lost(errno)) {
      lose(errno);
      return false;
    }
    if (n < static_cast<ssize_t>(sizeof cf)) return false;  // nothing waiting (or a short read: ignored)
    receive_us = steady_clock().now_us();
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_TIMESTAMP) {
        timeval tv{};
        std::memcpy(&tv, CMSG_DATA(c), sizeof tv);  // kernel receive time, wall clock -> steady clock
        const double age_s =
            wall_s() - (static_cast<double>(tv.tv_sec) + static_cast<double>(tv.tv_usec) * 1e-6);
        if (age_s >= 0.0 && age_s < 1.0) receive_us -= static_cast<std::int64_t>(age_s * 1e6);
      }
    }
    if (cf.can_id & CAN_ERR_FLAG) {
      ++stats_.error_frames;
      if (cf.can_id & CAN_ERR_BUSOFF) ++stats_.bus_off;
      continue;
    }
    if (cf.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG)) continue;
    f.id = cf.can_id & CAN_SFF_MASK;
    f.dlc = cf.can_dlc > 8 ? 8 : cf.can_dlc;
    std::memset(f.data, 0, sizeof f.data);
    std::memcpy(f.data, cf.data, f.dlc);
    ++stats_.received;
    return true;
  }
}

SendResult LogCanTransport::send(const kp_can_frame& f) {
  if (!writer_.write(f, wall_s())) {
    ++stats_.dropped;
    return SendResult::kError;
  }
  ++stats_.sent;
  return SendResult::kSent;
}

void TxQueue::set_frame(const kp_can_frame* frames, std::size_t n, std::int64_t latency_us) {
  captured_us_ = latency_us >= 0 ? clock_.now_us() - latency_us : -1;
  const std::size_t unsent = count_ - head_;
  stale_dropped_ += static_cast<std::uint32_t>(unsent);
  t_.stats().dropped += static_cast<std::uint32_t>(unsent);
  if (n > kCapacity) n = kCapacity;
  for (std::size_t i = 0; i < n; ++i) frames_[i] = frames[i];
  head_ = 0;
  count_ = n;
}

void TxQueue::set_status(const kp_can_frame& f) {
  for (std::size_t k = 0; k < cyclic_count_; ++k) {
    if (cyclic_[k].id != f.id) continue;
    ++stale_dropped_;  // the older one of this id was not sent in its cycle
    ++t_.stats().dropped;
    cyclic_[k] = f;
    return;
  }
  if (cyclic_count_ == kCyclic) {  // (only two cyclic ids exist): the highest id gives way
    ++stale_dropped_;
    ++t_.stats().dropped;
    --cyclic_count_;
  }
  std::size_t k = cyclic_count_++;
  for (; k > 0 && cyclic_[k - 1].id > f.id; --k) cyclic_[k] = cyclic_[k - 1];
  cyclic_[k] = f;
}

std::size_t TxQueue::pump() {
  std::size_t sent = 0;
  while (sent < burst_ && !empty()) {
    const bool cyclic = cyclic_count_ > 0;
    kp_can_frame& f = cyclic ? cyclic_[0] : frames_[head_];
    if (!cyclic && f.id == frame_id_ && captured_us_ >= 0 && f.dlc == 8) {
      const std::int64_t age = (clock_.now_us() - captured_us_) / 100;  // FRAME.latency (0.1 ms), at the send
      kp_can_put16(f.data + 4, static_cast<std::uint16_t>(age > 65535 ? 65535 : age));
    }
    const SendResult r = t_.send(f);
    if (r == SendResult::kQueueFull) break;  // keep it; try again at the next pump
    if (cyclic) {
      for (std::size_t k = 1; k < cyclic_count_; ++k) cyclic_[k - 1] = cyclic_[k];
      --cyclic_count_;
    } else {
      ++head_;
    }
    ++sent;
  }
  return (count_ - head_) + cyclic_count_;
}

}  // namespace kp
