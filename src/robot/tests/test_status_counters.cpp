// STATUS's counters: refused retries are not errors, a reset covers every counter and raises no flag.
#include <gtest/gtest.h>

#include "kp/status_counters.hpp"

namespace kp {
namespace {

// A bus that refuses the first `refusals` sends (a full controller queue), then takes everything.
class BackPressureBus : public CanTransport {
 public:
  explicit BackPressureBus(int refusals) : refusals_(refusals) {}
  SendResult send(const kp_can_frame&) override {
    if (refusals_ > 0) {
      --refusals_;
      ++stats_.queue_full;
      return SendResult::kQueueFull;
    }
    ++stats_.sent;
    return SendResult::kSent;
  }
  bool receive(kp_can_frame&, std::int64_t&) override { return false; }

 private:
  int refusals_;
};

TEST(StatusCounters, RefusedRetriesUnderBackPressureAreNotCanErrors) {
  BackPressureBus bus(1000);
  TxQueue q(bus, 1);
  kp_can_frame status{};
  status.id = 0x208;
  q.set_status(status);
  for (int k = 0; k < 1001 && !q.empty(); ++k) q.pump();  // refused 1000 times, then sent
  EXPECT_TRUE(q.empty());
  EXPECT_EQ(bus.stats().queue_full, 1000u);
  StatusCounters c;
  StatusInputs si;
  c.fill(raw_counters({}, 0, bus.stats()), si);
  EXPECT_EQ(si.can_errors, 0u);  // nothing was lost
  kp_can_frame frames[3]{};
  q.set_frame(frames, 3);
  q.set_frame(frames, 1);  // the three unsent are given up: lost
  c.fill(raw_counters({}, 0, bus.stats()), si);
  EXPECT_EQ(si.can_errors, 3u);
}

TEST(StatusCounters, AResetCoversEveryCounterAndRaisesNoBusErrorFlag) {
  SourceStats src;
  src.dropped = 7;
  src.skipped = 2;
  CanTransportStats bus;
  bus.dropped = 4;
  bus.error_frames = 5;
  StatusCounters c;
  StatusInputs si;
  c.fill(raw_counters(src, 3, bus), si);
  EXPECT_EQ(si.dropped_frames, 9u);
  EXPECT_EQ(si.deadline_misses, 3u);
  EXPECT_EQ(si.can_errors, 9u);
  EXPECT_TRUE(si.bus_error);  // five error frames since the start
  c.fill(raw_counters(src, 3, bus), si);
  EXPECT_FALSE(si.bus_error);  // none since the last STATUS
  c.reset(raw_counters(src, 3, bus));
  c.fill(raw_counters(src, 3, bus), si);
  EXPECT_EQ(si.dropped_frames, 0u);  // the source's counters too
  EXPECT_EQ(si.deadline_misses, 0u);
  EXPECT_EQ(si.can_errors, 0u);
  EXPECT_FALSE(si.bus_error);  // a reset is not a bus error
  src.skipped = 3;
  bus.error_frames = 6;
  c.fill(raw_counters(src, 4, bus), si);
  EXPECT_EQ(si.dropped_frames, 1u);
  EXPECT_EQ(si.deadline_misses, 1u);
  EXPECT_EQ(si.can_errors, 1u);
  EXPECT_TRUE(si.bus_error);
}

}  // namespace
}  // namespace kp
