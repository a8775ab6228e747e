// Eight-lane vectors (GCC vector extensions) and the loads and packs the stages share.
#pragma once

#include <cstdint>
#include <cstring>

#include "kp/types.hpp"

namespace kp::simd {

// 8 floats / 8 lane masks: one AVX register on x86-64-v3, two NEON registers on the robot's ARM board, plain
// scalar code elsewhere; the same IEEE operations in the same order as the scalar code they replace, so the
// same floats. Vector + scalar broadcasts the scalar. No function here returns a vector by value (without
// AVX that changes the ABI, and GCC warns); results come back through references.
typedef float V8 __attribute__((vector_size(32)));
typedef std::int32_t I8 __attribute__((vector_size(32)));
typedef std::uint8_t B8 __attribute__((vector_size(8)));    ///< eight mask bytes
typedef std::uint8_t B32 __attribute__((vector_size(32)));  ///< the bytes of an I8

/// Eight mask bytes (0 / 1) as lane masks (0 / -1).
inline void lanes_from_bytes(const std::uint8_t* m, I8& out) {
  B8 b;
  std::memcpy(&b, m, sizeof b);
  out = __builtin_convertvector(b != 0, I8);
}

/// Lane masks as eight bytes 0 / 1 in a word (byte k = lane k: little-endian).
inline std::uint64_t word_from_lanes(const I8& lanes) {
  const B32 bytes = reinterpret_cast<B32>(lanes & 1);
  const B8 b = __builtin_shufflevector(bytes, bytes, 0, 4, 8, 12, 16, 20, 24, 28);
  std::uint64_t w;
  std::memcpy(&w, &b, sizeof w);
  return w;
}

/// ... stored as mask bytes; returns the word.
inline std::uint64_t bytes_from_lanes(const I8& lanes, std::uint8_t* m) {
  const std::uint64_t w = word_from_lanes(lanes);
  std::memcpy(m, &w, sizeof w);
  return w;
}

/// Eight consecutive vertices as four vectors (x, y, h, depth): four loads and a transpose.
inline void load_vertices(const Vertex* p, V8& x, V8& y, V8& h, V8& d) {
  static_assert(sizeof(Vertex) == 16);
  V8 a, b, c, e;  // two vertices each
  std::memcpy(&a, p, sizeof a);
  std::memcpy(&b, p + 2, sizeof b);
  std::memcpy(&c, p + 4, sizeof c);
  std::memcpy(&e, p + 6, sizeof e);
  const V8 ab_lo = __builtin_shufflevector(a, b, 0, 4, 8, 12, 1, 5, 9, 13);
  const V8 ab_hi = __builtin_shufflevector(a, b, 2, 6, 10, 14, 3, 7, 11, 15);
  const V8 ce_lo = __builtin_shufflevector(c, e, 0, 4, 8, 12, 1, 5, 9, 13);
  const V8 ce_hi = __builtin_shufflevector(c, e, 2, 6, 10, 14, 3, 7, 11, 15);
  x = __builtin_shufflevector(ab_lo, ce_lo, 0, 1, 2, 3, 8, 9, 10, 11);
  y = __builtin_shufflevector(ab_lo, ce_lo, 4, 5, 6, 7, 12, 13, 14, 15);
  h = __builtin_shufflevector(ab_hi, ce_hi, 0, 1, 2, 3, 8, 9, 10, 11);
  d = __builtin_shufflevector(ab_hi, ce_hi, 4, 5, 6, 7, 12, 13, 14, 15);
}

}  // namespace kp::simd
