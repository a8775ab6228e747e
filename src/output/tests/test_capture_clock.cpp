// The capture clock on injected times: jitter removed, the lag taken off, drift followed, a new clock
// resynced.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>

#include "kp/capture_clock.hpp"

namespace kp {
namespace {

constexpr std::uint32_t kTicks = 2000000;  // 60 MHz ticks per 30 Hz frame
constexpr std::int64_t kPeriodUs = 33333, kLagUs = 33333;

TEST(CaptureClock, JitteredArrivalsGiveTheExposureTimes) {
  CaptureClock c(kLagUs);
  std::mt19937 rng(3);
  std::exponential_distribution<double> jitter(1.0 / 800.0);  // mean 0.8 ms of extra delay, a long tail
  const std::int64_t t0 = 5000000;                            // first exposure on the host clock (us)
  int within = 0;
  for (int f = 0; f < 300; ++f) {
    const std::int64_t exposure = t0 + static_cast<std::int64_t>(f) * kTicks / 60;
    const auto arrival = exposure + kLagUs + static_cast<std::int64_t>(jitter(rng));
    const std::int64_t got = c.exposure_us(static_cast<std::uint32_t>(123456u + f * kTicks), arrival);
    EXPECT_GE(got, exposure - 1);  // never before the exposure (the least delay is the true one or more)
    if (f >= 64) within += got - exposure <= 200 ? 1 : 0;
  }
  EXPECT_GE(within, 230);  // once the window is full: within 0.2 ms in nearly every frame
}

TEST(CaptureClock, TheDeviceClockWrapsWithoutAJump) {
  CaptureClock c(kLagUs);
  const std::uint32_t start = 0xFFFFFFFFu - 3 * kTicks;
  for (int f = 0; f < 8; ++f) {
    const std::int64_t exposure = 1000000 + f * kPeriodUs;
    const std::int64_t got = c.exposure_us(start + static_cast<std::uint32_t>(f) * kTicks, exposure + kLagUs);
    EXPECT_NEAR(static_cast<double>(got), static_cast<double>(exposure), 2.0) << f;
  }
}

TEST(CaptureClock, ANewDeviceClockIsFollowedAtOnce) {
  CaptureClock c(kLagUs);
  for (int f = 0; f < 10; ++f)
    (void)c.exposure_us(static_cast<std::uint32_t>(f) * kTicks, 100000 + f * kPeriodUs);
  // reopened: its timestamps start again from 0 while the host clock went on by 2 s
  const std::int64_t exposure = 3000000;
  EXPECT_NEAR(static_cast<double>(c.exposure_us(0, exposure + kLagUs)), static_cast<double>(exposure), 2.0);
}

TEST(CaptureClock, ALagOfZeroGivesTheSmoothedArrival) {
  CaptureClock c(0);
  EXPECT_EQ(c.exposure_us(0, 7000), 7000);
  EXPECT_EQ(c.exposure_us(kTicks, 7000 + kPeriodUs + 900), 7000 + kPeriodUs);  // the late arrival smoothed
}

}  // namespace
}  // namespace kp
