// Per-thread SCHED_FIFO and CPU affinity: pthread_setschedparam / sched_setaffinity(0) act on the caller
// only.
#include "kp/realtime.hpp"

#include <fmt/format.h>
#include <pthread.h>
#include <sched.h>
#include <spdlog/spdlog.h>

#include <cerrno>
#include <cstring>

namespace kp {

void apply_thread_settings(const ThreadSettings& s, const char* who) {
  if (s.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(s.cpu, &set);
    if (sched_setaffinity(0, sizeof set, &set) != 0)
      spdlog::warn("{}: CPU affinity {} refused: {}", who, s.cpu, std::strerror(errno));
  }
  if (s.fifo_priority > 0) {
    if (s.fifo_priority >= kIrqThreadPriority)
      spdlog::warn(
          "{}: SCHED_FIFO priority {} is at or above {}, the default priority of threaded interrupts: the "
          "CAN "
          "controller's interrupt thread would wait for this one",
          who, s.fifo_priority, kIrqThreadPriority);
    sched_param p{};
    p.sched_priority = s.fifo_priority;
    if (const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p); e != 0)
      spdlog::warn(
          "{}: SCHED_FIFO priority {} refused: {} (needs CAP_SYS_NICE or a LimitRTPRIO= at least that high; "
          "kernels with RT_GROUP_SCHED need a runtime budget)",
          who, s.fifo_priority, std::strerror(e));
  }
  spdlog::info("{}: {}", who, describe_this_thread());
}

std::string describe_this_thread() {
  int policy = 0;
  sched_param p{};
  pthread_getschedparam(pthread_self(), &policy, &p);
  std::string text = policy == SCHED_FIFO ? fmt::format("SCHED_FIFO priority {}", p.sched_priority)
                     : policy == SCHED_RR ? fmt::format("SCHED_RR priority {}", p.sched_priority)
                                          : std::string("normal scheduling");
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) != 0) return text;
  text += ", CPUs ";
  bool first = true;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (!CPU_ISSET(c, &set)) continue;
    int last = c;
    while (last + 1 < CPU_SETSIZE && CPU_ISSET(last + 1, &set)) ++last;
    text += fmt::format("{}{}", first ? "" : ",",
                        c == last ? fmt::format("{}", c) : fmt::format("{}-{}", c, last));
    first = false;
    c = last;
  }
  return text;
}

}  // namespace kp
