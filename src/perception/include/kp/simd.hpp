// Eight-lane vectors (GCC vector extensions) and the lane / bit conversions and row-bitset walks the stages
// share.
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>

#if defined(__AVX2__)
#include <immintrin.h>
#endif
#if defined(__aarch64__)
#include <arm_neon.h>
#endif

#include "kp/types.hpp"

namespace kp::simd {

// 8 floats / 8 lane masks: one AVX register on x86-64-v3, two NEON registers on the robot's ARM board, plain
// scalar code elsewhere; the same IEEE operations in the same order as the scalar code they replace, so the
// same floats. Vector + scalar broadcasts the scalar. No function here returns a vector by value (without
// AVX that changes the ABI, and GCC warns); results come back through references.
using V8 = float __attribute__((vector_size(32)));
using I8 = std::int32_t __attribute__((vector_size(32)));
using U16 = std::uint16_t __attribute__((vector_size(32)));  ///< sixteen raw values
using H8 = std::uint16_t __attribute__((vector_size(16)));   ///< eight raw values
using S16 = std::int16_t __attribute__((vector_size(32)));   ///< sixteen lane masks (0 / -1) or counts
using D4 = double __attribute__((vector_size(32)));          ///< four doubles (sums kept in double)
using F4 = float __attribute__((vector_size(16)));           ///< four floats

/// The low (lanes 0-3) and high (lanes 4-7) halves of v in double lanes.
inline void halves_to_doubles(const V8& v, D4& lo, D4& hi) {
  lo = __builtin_convertvector(__builtin_shufflevector(v, v, 0, 1, 2, 3), D4);
  hi = __builtin_convertvector(__builtin_shufflevector(v, v, 4, 5, 6, 7), D4);
}

/// Four interleaved points (x0 y0 x1 y1 ...) as their x and y in double lanes.
inline void points_to_doubles(const V8& v, D4& x, D4& y) {
  x = __builtin_convertvector(__builtin_shufflevector(v, v, 0, 2, 4, 6), D4);
  y = __builtin_convertvector(__builtin_shufflevector(v, v, 1, 3, 5, 7), D4);
}

/// Four doubles rounded to floats.
inline void doubles_to_floats(const D4& v, F4& out) {
  out = __builtin_convertvector(v, F4);
}

/// Eight interleaved points in a and b (x0 y0 ... x3 y3, x4 y4 ... x7 y7) as their x and their y.
inline void deinterleave(const V8& a, const V8& b, V8& x, V8& y) {
  x = __builtin_shufflevector(a, b, 0, 2, 4, 6, 8, 10, 12, 14);
  y = __builtin_shufflevector(a, b, 1, 3, 5, 7, 9, 11, 13, 15);
}

/// The eight x and y as interleaved points: x0 y0 ... x3 y3 in lo, x4 y4 ... x7 y7 in hi.
inline void interleave(const V8& x, const V8& y, V8& lo, V8& hi) {
  lo = __builtin_shufflevector(x, y, 0, 8, 1, 9, 2, 10, 3, 11);
  hi = __builtin_shufflevector(x, y, 4, 12, 5, 13, 6, 14, 7, 15);
}

/// out[k] = v[pick[k]] (pick: lane indices 0-7).
inline void permute(const V8& v, const I8& pick, V8& out) {
#if defined(__clang__)  // (clang, for clang-tidy, has no variable shuffle builtin)
  for (int k = 0; k < 8; ++k) out[k] = v[pick[k] & 7];
#else
  out = __builtin_shuffle(v, pick);
#endif
}

/// v with its halves swapped (lanes 4-7, 0-3), its pairs swapped within each half (2 3 0 1 ...), or its
/// neighbours swapped (1 0 3 2 ...): the three steps of a fold across lanes.
inline void swap_halves(const V8& v, V8& out) {
  out = __builtin_shufflevector(v, v, 4, 5, 6, 7, 0, 1, 2, 3);
}
inline void swap_pairs(const V8& v, V8& out) {
  out = __builtin_shufflevector(v, v, 2, 3, 0, 1, 6, 7, 4, 5);
}
inline void swap_neighbours(const V8& v, V8& out) {
  out = __builtin_shufflevector(v, v, 1, 0, 3, 2, 5, 4, 7, 6);
}

/// Whether any lane is nonzero.
inline bool any(const S16& v) {
#if defined(__AVX__)
  using Q4 = long long __attribute__((vector_size(32)));
  const Q4 q = reinterpret_cast<Q4>(v);
  return !__builtin_ia32_ptestz256(q, q);
#else
  std::uint64_t w[4];
  std::memcpy(w, &v, sizeof w);
  return (w[0] | w[1] | w[2] | w[3]) != 0;
#endif
}

/// Eight raw values from p as floats (exact: integers below 2^24). One widening and one conversion per
/// register; GCC's __builtin_convertvector splits it on x86 and goes lane by lane on ARM.
inline void floats_from_raw(const std::uint16_t* p, V8& out) {
#if defined(__AVX2__)
  const __m256 f =
      _mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p))));
  std::memcpy(&out, &f, sizeof out);
#elif defined(__aarch64__)
  const uint16x8_t q = vld1q_u16(p);
  const float32x4_t lo = vcvtq_f32_u32(vmovl_u16(vget_low_u16(q))), hi = vcvtq_f32_u32(vmovl_high_u16(q));
  std::memcpy(&out, &lo, sizeof lo);
  std::memcpy(reinterpret_cast<char*>(&out) + sizeof lo, &hi, sizeof hi);
#else
  H8 q;
  std::memcpy(&q, p, sizeof q);
  out = __builtin_convertvector(q, V8);
#endif
}

/// Lane masks as eight bits: bit k set where lane k is true (movemask on x86, two NEON sums on ARM).
inline std::uint32_t bits_from_lanes(const I8& lanes) {
#if defined(__AVX__)
  return static_cast<std::uint32_t>(__builtin_ia32_movmskps256(reinterpret_cast<V8>(lanes)));
#elif defined(__aarch64__)
  uint32x4_t lo, hi;
  std::memcpy(&lo, &lanes, sizeof lo);
  std::memcpy(&hi, reinterpret_cast<const char*>(&lanes) + sizeof lo, sizeof hi);
  const uint32x4_t w = {1, 2, 4, 8};
  return vaddvq_u32(vandq_u32(lo, w)) | (vaddvq_u32(vandq_u32(hi, w)) << 4);
#else
  std::uint32_t bits = 0;
  for (int k = 0; k < 8; ++k) bits |= static_cast<std::uint32_t>(lanes[k] & 1) << k;
  return bits;
#endif
}

/// Eight bits (bit k = lane k) as lane masks.
inline void lanes_from_bits(std::uint32_t bits, I8& out) {
  const I8 weight = {1, 2, 4, 8, 16, 32, 64, 128};
  out = ((weight & static_cast<std::int32_t>(bits)) != 0);
}

/// Eight bits as eight mask bytes 0 / 1 in a little-endian word (bit k to byte k).
inline std::uint64_t bytes_from_bits(std::uint32_t bits) {
#if defined(__BMI2__)
  return __builtin_ia32_pdep_di(bits, 0x0101010101010101ull);
#else
  // byte k keeps bit k of bits repeated in every byte; a nonzero byte becomes 1
  const std::uint64_t x = (std::uint64_t{bits & 0xffu} * 0x0101010101010101ull) & 0x8040201008040201ull;
  constexpr std::uint64_t kLow7 = 0x7f7f7f7f7f7f7f7full;
  return ((((x & kLow7) + kLow7) | x) >> 7) & 0x0101010101010101ull;
#endif
}

/// Whether a row bitset has no set bit.
inline bool row_empty(const MaskRow& row) {
  std::uint64_t any = 0;
  for (const std::uint64_t w : row) any |= w;
  return !any;
}

/// Calls f(g, bits8) for every group of eight columns (g: 0-79, columns 8 g to 8 g + 7) of a row bitset that
/// holds a set bit, in order (bits8: the group's bits, bit k = column 8 g + k); an empty row costs kRowWords
/// tests.
template <class F>
inline void for_each_busy_group_in_bits(const MaskRow& row, F&& f) {
  for (int w = 0; w < kRowWords; ++w) {
    for (std::uint64_t bits = row[static_cast<std::size_t>(w)]; bits;) {
      const int b = std::countr_zero(bits) / 8;
      const auto bits8 = static_cast<std::uint32_t>(bits >> (8 * b)) & 0xffu;
      bits &= ~(std::uint64_t{0xff} << (8 * b));
      f(w * 8 + b, bits8);
    }
  }
}

/// Builds out from in group by group: each group of eight columns of in that holds a set bit becomes f(g,
/// bits8) (its low byte, as for_each_busy_group_in_bits calls it), the others 0; each word is built in a
/// register and written once. out may be in.
template <class F>
inline void map_busy_groups_in_bits(const MaskRow& in, MaskRow& out, F&& f) {
  for (int w = 0; w < kRowWords; ++w) {
    std::uint64_t bits = in[static_cast<std::size_t>(w)], word = 0;
    while (bits) {
      const int b = std::countr_zero(bits) / 8;
      const auto bits8 = static_cast<std::uint32_t>(bits >> (8 * b)) & 0xffu;
      bits &= ~(std::uint64_t{0xff} << (8 * b));
      word |= (std::uint64_t{f(w * 8 + b, bits8)} & 0xffu) << (8 * b);
    }
    out[static_cast<std::size_t>(w)] = word;
  }
}

/// Replaces the bits of every group of a row bitset that holds a set bit by f(g, bits8) (its low byte),
/// group by group in order as for_each_busy_group_in_bits.
template <class F>
inline void rewrite_busy_groups_in_bits(MaskRow& row, F&& f) {
  if (row_empty(row)) return;  // (most rows of a sparse frame)
  map_busy_groups_in_bits(row, row, f);
}

}  // namespace kp::simd
