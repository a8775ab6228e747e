// The stall watch on an injected clock: stalled after two frame periods, a reopen due after the stall time.
#include <gtest/gtest.h>

#include "kp/stall_watch.hpp"

namespace kp {
namespace {

constexpr std::int64_t kPeriod = 33333, kReopen = 1000000;  // 30 Hz, 1 s (us)

TEST(StallWatch, FramesAtTheRateNeverStall) {
  StallWatch w(kPeriod, kReopen);
  w.opened(1000);
  for (std::int64_t t = 1000; t < 5000000; t += kPeriod) {
    EXPECT_FALSE(w.stalled(t + kPeriod - 1));
    w.frame(t + kPeriod);
  }
}

TEST(StallWatch, TwoPeriodsWithoutAFrameStallAndTheStallTimeDuesAReopen) {
  StallWatch w(kPeriod, kReopen);
  w.opened(0);
  w.frame(100000);
  EXPECT_FALSE(w.stalled(100000 + 2 * kPeriod));  // two periods: still on time (a late frame)
  EXPECT_TRUE(w.stalled(100000 + 2 * kPeriod + 1));
  EXPECT_EQ(w.silent_us(100000 + kPeriod), 0);
  EXPECT_EQ(w.silent_us(100000 + 500000), 500000);
  EXPECT_FALSE(w.reopen_due(100000 + kReopen - 1));
  EXPECT_TRUE(w.reopen_due(100000 + kReopen));
  w.frame(100000 + kReopen + 5);  // a frame ends the stall
  EXPECT_FALSE(w.stalled(100000 + kReopen + 10));
  EXPECT_FALSE(w.reopen_due(100000 + kReopen + 10));
}

TEST(StallWatch, AReopenedDeviceOwesItsFirstFrameFromTheOpen) {
  StallWatch w(kPeriod, kReopen);
  w.opened(0);
  EXPECT_TRUE(w.reopen_due(kReopen));  // never a frame
  w.opened(2 * kReopen);               // reopened: the clock starts again
  EXPECT_FALSE(w.stalled(2 * kReopen + kPeriod));
  EXPECT_FALSE(w.reopen_due(3 * kReopen - 1));
  EXPECT_TRUE(w.reopen_due(3 * kReopen));
}

}  // namespace
}  // namespace kp
