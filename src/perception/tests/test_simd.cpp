// The vector helpers' lanes and bits, and the run-time choice of the AVX2 copy.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>

#include "kp/simd.hpp"

namespace kp {
namespace {

TEST(Simd, TheAvx2CopyIsWantedOnlyOnACpuThatHasItAndNotWhenTheBaselineIsForced) {
  EXPECT_TRUE(simd::avx2_wanted(nullptr, true));
  EXPECT_TRUE(simd::avx2_wanted("", true));
  EXPECT_FALSE(simd::avx2_wanted("baseline", true));
  EXPECT_FALSE(simd::avx2_wanted(nullptr, false));
  EXPECT_FALSE(simd::avx2_wanted("avx2", false));  // (it cannot be forced onto a CPU without it)
}

TEST(Simd, TheActiveKernelsFollowTheBuildTheCpuAndKpSimd) {
  const char* forced = std::getenv("KP_SIMD");
  const bool baseline = forced && std::strcmp(forced, "baseline") == 0;
  const bool cpu_has_v3 = simd::cpu_has_x86_64_v3();
  const bool avx2 =
      simd::dispatching() ? cpu_has_v3 && !baseline : std::strcmp(simd::kernel_name(), "avx2") == 0;
  EXPECT_EQ(simd::avx2_active(), simd::dispatching() && avx2);
  EXPECT_STREQ(simd::active_kernels(), avx2 ? "avx2" : simd::kernel_name());
}

TEST(Simd, LaneMasksBecomeBitsAndBack) {
  for (std::uint32_t bits = 0; bits < 256; ++bits) {
    simd::I8 lanes;
    simd::lanes_from_bits(bits, lanes);
    EXPECT_EQ(simd::bits_from_lanes(lanes), bits);
    EXPECT_EQ(simd::any(lanes), bits != 0);
    EXPECT_EQ(simd::all(lanes), bits == 255u);
    EXPECT_EQ(simd::count_bits8(bits), __builtin_popcount(bits));
  }
}

TEST(Simd, SelectAndPermuteMoveWholeLanes) {
  const simd::V8 a = {0.5f, -1.0f, 2.0f, -0.0f, 4.0f, 5.5f, -6.0f, 7.0f};
  const simd::V8 b = {10.0f, 11.0f, 12.0f, 13.0f, 14.0f, 15.0f, 16.0f, 17.0f};
  const simd::I8 odd = {0, -1, 0, -1, 0, -1, 0, -1};
  const simd::V8 s = simd::select(odd, a, b);
  const simd::I8 reverse = {7, 6, 5, 4, 3, 2, 1, 0};
  simd::V8 r;
  simd::permute(a, reverse, r);
  const simd::V8 m = simd::abs(a);
  for (int k = 0; k < 8; ++k) {
    EXPECT_EQ(s[k], k % 2 ? a[k] : b[k]);
    EXPECT_EQ(r[k], a[7 - k]);
    EXPECT_EQ(m[k], std::abs(a[k]));
  }
  EXPECT_FALSE(std::signbit(m[3]));  // |-0| is +0
}

TEST(Simd, SixteenBitLaneMasksBecomeThirtyTwoBitsInLaneOrder) {
  for (const std::uint32_t bits : {0u, 1u, 0x80000000u, 0xffffffffu, 0x0001ffffu, 0x12345678u, 0xa5a5005au}) {
    std::int16_t la[16], lb[16];
    for (int k = 0; k < 16; ++k) {
      la[k] = static_cast<std::int16_t>((bits >> k) & 1u ? -1 : 0);
      lb[k] = static_cast<std::int16_t>((bits >> (16 + k)) & 1u ? -1 : 0);
    }
    simd::S16 a, b;
    std::memcpy(&a, la, sizeof a);
    std::memcpy(&b, lb, sizeof b);
    EXPECT_EQ(simd::bits_from_lanes(a, b), bits) << std::hex << bits;
    EXPECT_EQ(simd::all(a), (bits & 0xffffu) == 0xffffu);
  }
}

TEST(Simd, MinAndMaxAreTheSelectsTheyReplace) {
  const simd::V8 a = {0.5f, -1.0f, 2.0f, 3.0f, 1e9f, -1e9f, 7.0f, 7.0f};
  const simd::V8 b = {1.0f, -2.0f, 2.0f, -3.0f, 4.0f, 5.5f, std::nanf(""), 8.0f};
  const simd::V8 lo = simd::min_of(a, b), hi = simd::max_of(a, b);
  for (int k = 0; k < 6; ++k) {  // (lanes 6: a NaN in b, where NEON differs, as simd.hpp says)
    EXPECT_EQ(lo[k], a[k] < b[k] ? a[k] : b[k]);
    EXPECT_EQ(hi[k], a[k] > b[k] ? a[k] : b[k]);
  }
  EXPECT_EQ(lo[7], 7.0f);
  EXPECT_EQ(hi[7], 8.0f);
  const simd::V8 n = {std::nanf(""), 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f};
  EXPECT_EQ(simd::min_of(n, b)[0], b[0]);  // a NaN in a gives b on every path
  EXPECT_EQ(simd::max_of(n, b)[0], b[0]);
}

TEST(Simd, RawValuesReadAsSignedKeepTheirBits) {
  simd::U16 q = {};
  q = q + static_cast<std::uint16_t>(0x8001u);
  const simd::S16 s = simd::as_signed(q);
  for (int k = 0; k < 16; ++k) EXPECT_EQ(s[k], static_cast<std::int16_t>(-32767));
}

}  // namespace
}  // namespace kp
