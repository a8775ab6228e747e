// Per-thread real-time settings (SCHED_FIFO priority, CPU affinity), applied by each thread to itself and
// reported as the kernel has them.
#pragma once

#include <string>

namespace kp {

/// The default priority of the kernel's threaded interrupt handlers (the MCP2515's among them): a thread of
/// the firmware at or above it would keep the CAN interrupt waiting.
inline constexpr int kIrqThreadPriority = 50;

/// A thread's scheduling.
struct ThreadSettings {
  int fifo_priority = 0;  ///< SCHED_FIFO priority 1-99; 0 leaves the policy as inherited
  int cpu = -1;           ///< the only CPU to run on; -1 leaves the affinity as inherited
};

/// Applies s to the calling thread (each refused setting is reported and the thread runs without it) and
/// logs, under the name who, what the kernel then reports for it.
void apply_thread_settings(const ThreadSettings& s, const char* who);

/// The calling thread's scheduling as the kernel reports it: "SCHED_FIFO priority 45, CPUs 0-3".
std::string describe_this_thread();

}  // namespace kp
