// Eight-lane vectors and the lane / bit conversions and row-bitset walks the stages share. No builtin or
// intrinsic of any ISA is used outside this header.
#pragma once

#include <bit>
#include <cstdint>
#include <cstring>
#include <type_traits>

#if defined(__AVX2__)
#include <immintrin.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__aarch64__)
#include <arm_neon.h>
#endif

#include "kp/types.hpp"

namespace kp::simd {

// 8 floats / 8 lane masks, and the other 32-byte lane sets: one AVX register on x86-64-v3; elsewhere (the
// robot's NEON, the x86-64 baseline's SSE2) a pair of 128-bit registers, because GCC 12 turns a compare or
// a select of 32-byte vectors into one scalar instruction per lane there. Both forms are written alike:
// operators, select() for "mask ? a : b", v[k] to read a lane. Every lane sees the same IEEE operations in
// the same order in both, so the same floats. Vector + scalar broadcasts the scalar.
using F4 = float __attribute__((vector_size(16)));          ///< four floats
using I4 = std::int32_t __attribute__((vector_size(16)));   ///< four lane masks
using H8 = std::uint16_t __attribute__((vector_size(16)));  ///< eight raw values
using M8 = std::int16_t __attribute__((vector_size(16)));   ///< eight 16-bit lane masks
using D2 = double __attribute__((vector_size(16)));         ///< two doubles

#if defined(__AVX2__)
using V8 = float __attribute__((vector_size(32)));
using I8 = std::int32_t __attribute__((vector_size(32)));
using U16 = std::uint16_t __attribute__((vector_size(32)));  ///< sixteen raw values
using S16 = std::int16_t __attribute__((vector_size(32)));   ///< sixteen lane masks (0 / -1) or counts
using D4 = double __attribute__((vector_size(32)));          ///< four doubles (sums kept in double)

/// mask ? a : b, lane by lane.
template <class M, class V>
inline V select(const M& mask, const V& a, const V& b) {
  return mask ? a : b;
}
#else
/// Two 128-bit vectors H as one of twice the lanes: lo holds lanes 0 to kHalf - 1.
template <class H>
struct Pair {
  using Lane = std::remove_cvref_t<decltype(H{}[0])>;
  using Mask = Pair<decltype(H{} < H{})>;
  static constexpr int kHalf = sizeof(H) / sizeof(Lane);
  H lo, hi;

  Pair() = default;  // (uninitialised; "= {}" gives zeros)
  Pair(const H& l, const H& h) : lo(l), hi(h) {}
  template <class... T>
  requires(sizeof...(T) == 2 * kHalf) Pair(T... lanes) {  // (not explicit: {a, b, ...} as for a vector)
    const Lane v[] = {static_cast<Lane>(lanes)...};
    std::memcpy(this, v, sizeof v);
  }
  Lane operator[](int k) const { return k < kHalf ? lo[k] : hi[k - kHalf]; }

#define KP_PAIR_BINARY(op)                                \
  friend Pair operator op(const Pair& a, const Pair& b) { \
    return {a.lo op b.lo, a.hi op b.hi};                  \
  }                                                       \
  friend Pair operator op(const Pair& a, Lane s) {        \
    return {a.lo op s, a.hi op s};                        \
  }                                                       \
  friend Pair operator op(Lane s, const Pair& a) {        \
    return {s op a.lo, s op a.hi};                        \
  }                                                       \
  Pair& operator op##=(const Pair& b) {                   \
    return *this = *this op b;                            \
  }
#define KP_PAIR_COMPARE(op)                               \
  friend Mask operator op(const Pair& a, const Pair& b) { \
    return {a.lo op b.lo, a.hi op b.hi};                  \
  }                                                       \
  friend Mask operator op(const Pair& a, Lane s) {        \
    return {a.lo op s, a.hi op s};                        \
  }
  KP_PAIR_BINARY(+)
  KP_PAIR_BINARY(-)
  KP_PAIR_BINARY(*)
  KP_PAIR_BINARY(/)
  KP_PAIR_BINARY(&)
  KP_PAIR_BINARY(|)
  KP_PAIR_COMPARE(<)
  KP_PAIR_COMPARE(<=)
  KP_PAIR_COMPARE(>)
  KP_PAIR_COMPARE(>=)
  KP_PAIR_COMPARE(==)
  KP_PAIR_COMPARE(!=)
#undef KP_PAIR_BINARY
#undef KP_PAIR_COMPARE
  friend Pair operator-(const Pair& a) {
    return {-a.lo, -a.hi};
  }
  friend Pair operator~(const Pair& a) {
    return {~a.lo, ~a.hi};
  }
};

using V8 = Pair<F4>;
using I8 = Pair<I4>;
using U16 = Pair<H8>;  ///< sixteen raw values
using S16 = Pair<M8>;  ///< sixteen lane masks (0 / -1) or counts
using D4 = Pair<D2>;   ///< four doubles (sums kept in double)

/// mask ? a : b, lane by lane.
template <class M, class H>
inline Pair<H> select(const Pair<M>& mask, const Pair<H>& a, const Pair<H>& b) {
  return {mask.lo ? a.lo : b.lo, mask.hi ? a.hi : b.hi};
}
#endif

/// Loads out from p: eight floats, sixteen raw values, four points as x0 y0 ... x3 y3, or one native
/// register (no alignment needed; a pair half by half, so that GCC keeps it in registers).
template <class V, class T>
inline void load(const T* p, V& out) {
  static_assert(std::is_trivially_copyable_v<T> && sizeof(V) % sizeof(T) == 0);
  const auto* from = reinterpret_cast<const char*>(p);
#if defined(__AVX2__)
  std::memcpy(&out, from, sizeof out);
#else
  if constexpr (sizeof(V) == 16) {
    std::memcpy(&out, from, sizeof out);
  } else {
    std::memcpy(&out.lo, from, sizeof out.lo);
    std::memcpy(&out.hi, from + sizeof out.lo, sizeof out.hi);
  }
#endif
}

/// Stores v at p (no alignment needed).
template <class V, class T>
inline void store(T* p, const V& v) {
  static_assert(std::is_trivially_copyable_v<T> && sizeof(V) % sizeof(T) == 0);
  auto* to = reinterpret_cast<char*>(p);  // (T may have constructors: Point2f)
#if defined(__AVX2__)
  std::memcpy(to, &v, sizeof v);
#else
  if constexpr (sizeof(V) == 16) {
    std::memcpy(to, &v, sizeof v);
  } else {
    std::memcpy(to, &v.lo, sizeof v.lo);
    std::memcpy(to + sizeof v.lo, &v.hi, sizeof v.hi);
  }
#endif
}

// The widest native float register and its lane masks: V8 / I8 with AVX2, F4 / I4 elsewhere. A loop with
// many accumulators runs over one lane group at a time in these (lanes 0-3, then 4-7, of every eight
// samples): each lane then sums the same samples in the same order as in a V8, and the accumulators stay in
// registers where pairs of them would spill.
#if defined(__AVX2__)
using NativeF = V8;
using NativeI = I8;
#else
using NativeF = F4;
using NativeI = I4;
#endif
constexpr int kNativeLanes = sizeof(NativeF) / sizeof(float);

/// Lane group k (0 .. kNativePerV8 - 1: lanes k * kNativeLanes onwards) of an eight-lane vector as a native
/// register, and a native register as an eight-lane vector (its lanes repeated outside AVX2).
constexpr int kNativePerV8 = 8 / kNativeLanes;
#if defined(__AVX2__)
template <class V>
inline V native_group(const V& v, int /*k*/) {
  return v;
}
inline V8 widen(const NativeF& v) {
  return v;
}
#else
template <class H>
inline H native_group(const Pair<H>& v, int k) {
  return k == 0 ? v.lo : v.hi;
}
inline V8 widen(const NativeF& v) {
  return {v, v};
}

/// mask ? a : b for native registers outside AVX2 (where they are V8 / I8 and select() above applies).
template <class V>
requires(sizeof(V) == 16) inline V select(const NativeI& mask, const V& a, const V& b) {
  return mask ? a : b;
}
#endif

/// Lane counts as floats (exact below 2^24).
inline NativeF to_floats(const NativeI& v) {
  return __builtin_convertvector(v, NativeF);
}

/// Which kernels this build's vector code uses: "avx2", "neon" or "sse2" (for the code compiled here; see
/// active_kernels() for what runs).
constexpr const char* kernel_name() {
#if defined(__AVX2__)
  return "avx2";
#elif defined(__aarch64__)
  return "neon";
#else
  return "sse2";
#endif
}

// Run-time dispatch (docs/performance.md). The default x86-64 build (KP_SIMD_DISPATCH) also carries the
// stages compiled for x86-64-v3 (KP_SIMD_AVX2_COPY): each stage's entry (filter_field, FloorFitter::fit,
// Labeler::label, Classifier::classify) starts with KP_DISPATCH, which hands the call to its _avx2 twin
// when avx2_active(). In the copy KP_AVX2_ENTRY names the entry name_avx2 and KP_DISPATCH is empty.
#if defined(KP_SIMD_AVX2_COPY)
#define KP_AVX2_ENTRY(name) name##_avx2
#define KP_DISPATCH(call)
#elif defined(KP_SIMD_DISPATCH)
#define KP_AVX2_ENTRY(name) name
#define KP_DISPATCH(call) \
  if (::kp::simd::avx2_active()) return call
#else
#define KP_AVX2_ENTRY(name) name
#define KP_DISPATCH(call)
#endif

/// Whether the stages run their AVX2 copy: in a dispatching build, when the CPU has x86-64-v3 and the
/// environment does not set KP_SIMD=baseline (decided once); elsewhere false.
bool avx2_active();

/// What the stages run: "avx2" (built for it, or picked at run time), "neon" or "sse2".
const char* active_kernels();

/// Whether this build carries the AVX2 copy (the default x86-64 build, sanitizers aside).
bool dispatching();

/// Whether the CPU runs x86-64-v3 code (AVX2, FMA, BMI2, ...); false off x86.
bool cpu_has_x86_64_v3();

/// The choice avx2_active() makes from KP_SIMD's value (null: unset) and whether the CPU has x86-64-v3:
/// the copy unless KP_SIMD is "baseline" or the CPU lacks it.
bool avx2_wanted(const char* kp_simd, bool cpu_has_x86_64_v3);

/// v's lanes where mask is set, +0 elsewhere (as mask ? v : 0, by one AND).
inline V8 zero_unless(const I8& mask, const V8& v) {
#if defined(__AVX2__)
  return reinterpret_cast<V8>(mask & reinterpret_cast<I8>(v));
#else
  return {reinterpret_cast<F4>(mask.lo & reinterpret_cast<I4>(v.lo)),
          reinterpret_cast<F4>(mask.hi & reinterpret_cast<I4>(v.hi))};
#endif
}

/// v's lanes where mask is set, +0 elsewhere, and |v|, for four lanes.
inline F4 zero_unless(const I4& mask, const F4& v) {
  return reinterpret_cast<F4>(mask & reinterpret_cast<I4>(v));
}
inline F4 abs(const F4& v) {
  return reinterpret_cast<F4>(reinterpret_cast<I4>(v) & 0x7fffffff);
}

/// |v| lane by lane (the sign bit cleared).
inline V8 abs(const V8& v) {
#if defined(__AVX2__)
  return reinterpret_cast<V8>(reinterpret_cast<I8>(v) & 0x7fffffff);
#else
  return {reinterpret_cast<F4>(reinterpret_cast<I4>(v.lo) & 0x7fffffff),
          reinterpret_cast<F4>(reinterpret_cast<I4>(v.hi) & 0x7fffffff)};
#endif
}

/// a < b ? a : b and a > b ? a : b, lane by lane: minps / maxps on x86; NEON's fminnm / fmaxnm, where a
/// select would take a compare and a bit select per half. The two agree on every input except a zero
/// against a zero of the other sign (NEON gives -0 for the minimum and +0 for the maximum) and a NaN in b
/// (NEON gives a); a NaN in a gives b on both. The stages apply them to finite vertices and to
/// accumulators that start finite, where a -0 would need a camera origin of exactly -0 mm, and would
/// change no comparison and no difference.
inline F4 min_of(const F4& a, const F4& b) {
#if defined(__aarch64__)
  return vminnmq_f32(a, b);
#else
  return a < b ? a : b;
#endif
}
inline F4 max_of(const F4& a, const F4& b) {
#if defined(__aarch64__)
  return vmaxnmq_f32(a, b);
#else
  return a > b ? a : b;
#endif
}
inline V8 min_of(const V8& a, const V8& b) {
#if defined(__AVX2__)
  return select(a < b, a, b);
#else
  return {min_of(a.lo, b.lo), min_of(a.hi, b.hi)};
#endif
}
inline V8 max_of(const V8& a, const V8& b) {
#if defined(__AVX2__)
  return select(a > b, a, b);
#else
  return {max_of(a.lo, b.lo), max_of(a.hi, b.hi)};
#endif
}

/// The square roots of the lanes (correctly rounded, as std::sqrt).
inline V8 sqrt(const V8& v) {
#if defined(__AVX2__)
  return _mm256_sqrt_ps(v);
#elif defined(__aarch64__)
  return {vsqrtq_f32(v.lo), vsqrtq_f32(v.hi)};
#else
  return {_mm_sqrt_ps(v.lo), _mm_sqrt_ps(v.hi)};
#endif
}
inline D4 sqrt(const D4& v) {
#if defined(__AVX2__)
  return _mm256_sqrt_pd(v);
#elif defined(__aarch64__)
  return {vsqrtq_f64(v.lo), vsqrtq_f64(v.hi)};
#else
  return {_mm_sqrt_pd(v.lo), _mm_sqrt_pd(v.hi)};
#endif
}

/// Four floats as doubles (exact).
inline D4 to_doubles(const F4& v) {
#if defined(__AVX2__)
  return _mm256_cvtps_pd(v);
#elif defined(__aarch64__)
  return {vcvt_f64_f32(vget_low_f32(v)), vcvt_high_f64_f32(v)};
#else
  return {_mm_cvtps_pd(v), _mm_cvtps_pd(_mm_movehl_ps(v, v))};
#endif
}

/// The low (lanes 0-3) and high (lanes 4-7) halves of v in double lanes.
inline void halves_to_doubles(const V8& v, D4& lo, D4& hi) {
#if defined(__AVX2__)
  lo = to_doubles(__builtin_shufflevector(v, v, 0, 1, 2, 3));
  hi = to_doubles(__builtin_shufflevector(v, v, 4, 5, 6, 7));
#else
  lo = to_doubles(v.lo);
  hi = to_doubles(v.hi);
#endif
}

/// Eight interleaved points in a and b (x0 y0 ... x3 y3, x4 y4 ... x7 y7) as their x and their y.
inline void deinterleave(const V8& a, const V8& b, V8& x, V8& y) {
#if defined(__AVX2__)
  x = __builtin_shufflevector(a, b, 0, 2, 4, 6, 8, 10, 12, 14);
  y = __builtin_shufflevector(a, b, 1, 3, 5, 7, 9, 11, 13, 15);
#else
  x = {__builtin_shufflevector(a.lo, a.hi, 0, 2, 4, 6), __builtin_shufflevector(b.lo, b.hi, 0, 2, 4, 6)};
  y = {__builtin_shufflevector(a.lo, a.hi, 1, 3, 5, 7), __builtin_shufflevector(b.lo, b.hi, 1, 3, 5, 7)};
#endif
}

/// Four interleaved points (x0 y0 x1 y1 ...) as their x and y in double lanes.
inline void points_to_doubles(const V8& v, D4& x, D4& y) {
#if defined(__AVX2__)
  x = to_doubles(__builtin_shufflevector(v, v, 0, 2, 4, 6));
  y = to_doubles(__builtin_shufflevector(v, v, 1, 3, 5, 7));
#else
  x = to_doubles(__builtin_shufflevector(v.lo, v.hi, 0, 2, 4, 6));
  y = to_doubles(__builtin_shufflevector(v.lo, v.hi, 1, 3, 5, 7));
#endif
}

/// Four doubles rounded to floats.
inline void doubles_to_floats(const D4& v, F4& out) {
#if defined(__AVX2__)
  out = _mm256_cvtpd_ps(v);
#elif defined(__aarch64__)
  out = vcvt_high_f32_f64(vcvt_f32_f64(v.lo), v.hi);
#else
  out = _mm_movelh_ps(_mm_cvtpd_ps(v.lo), _mm_cvtpd_ps(v.hi));
#endif
}

/// The eight x and y as interleaved points: x0 y0 ... x3 y3 in lo, x4 y4 ... x7 y7 in hi.
inline void interleave(const V8& x, const V8& y, V8& lo, V8& hi) {
#if defined(__AVX2__)
  lo = __builtin_shufflevector(x, y, 0, 8, 1, 9, 2, 10, 3, 11);
  hi = __builtin_shufflevector(x, y, 4, 12, 5, 13, 6, 14, 7, 15);
#else
  lo = {__builtin_shufflevector(x.lo, y.lo, 0, 4, 1, 5), __builtin_shufflevector(x.lo, y.lo, 2, 6, 3, 7)};
  hi = {__builtin_shufflevector(x.hi, y.hi, 0, 4, 1, 5), __builtin_shufflevector(x.hi, y.hi, 2, 6, 3, 7)};
#endif
}

/// out[k] = v[pick[k]] (pick: lane indices 0-7).
inline void permute(const V8& v, const I8& pick, V8& out) {
#if defined(__clang__)  // (clang, for clang-tidy, has no variable shuffle builtin)
  float lanes[8];
  for (int k = 0; k < 8; ++k) lanes[k] = v[pick[k] & 7];
  std::memcpy(&out, lanes, sizeof lanes);
#elif defined(__AVX2__)
  out = __builtin_shuffle(v, pick);
#elif defined(__aarch64__)
  // a byte table lookup: lane p is bytes 4 p to 4 p + 3 of the pair
  const uint8x16x2_t table = {{vreinterpretq_u8_f32(v.lo), vreinterpretq_u8_f32(v.hi)}};
  const uint32x4_t spread = vdupq_n_u32(0x04040404u), within = vdupq_n_u32(0x03020100u);
  const uint32x4_t lo = vmlaq_u32(within, vreinterpretq_u32_s32(pick.lo), spread);
  const uint32x4_t hi = vmlaq_u32(within, vreinterpretq_u32_s32(pick.hi), spread);
  out = {vreinterpretq_f32_u8(vqtbl2q_u8(table, vreinterpretq_u8_u32(lo))),
         vreinterpretq_f32_u8(vqtbl2q_u8(table, vreinterpretq_u8_u32(hi)))};
#else
  float lanes[8], picked[8];  // (SSE2 has no variable shuffle)
  std::memcpy(lanes, &v, sizeof lanes);
  for (int k = 0; k < 8; ++k) picked[k] = lanes[pick[k] & 7];
  std::memcpy(&out, picked, sizeof picked);
#endif
}

/// v with its halves swapped (lanes 4-7, 0-3), its pairs swapped within each half (2 3 0 1 ...), or its
/// neighbours swapped (1 0 3 2 ...): the three steps of a fold across lanes.
inline void swap_halves(const V8& v, V8& out) {
#if defined(__AVX2__)
  out = __builtin_shufflevector(v, v, 4, 5, 6, 7, 0, 1, 2, 3);
#else
  out = {v.hi, v.lo};
#endif
}
inline void swap_pairs(const V8& v, V8& out) {
#if defined(__AVX2__)
  out = __builtin_shufflevector(v, v, 2, 3, 0, 1, 6, 7, 4, 5);
#else
  out = {__builtin_shufflevector(v.lo, v.lo, 2, 3, 0, 1), __builtin_shufflevector(v.hi, v.hi, 2, 3, 0, 1)};
#endif
}
inline void swap_neighbours(const V8& v, V8& out) {
#if defined(__AVX2__)
  out = __builtin_shufflevector(v, v, 1, 0, 3, 2, 5, 4, 7, 6);
#else
  out = {__builtin_shufflevector(v.lo, v.lo, 1, 0, 3, 2), __builtin_shufflevector(v.hi, v.hi, 1, 0, 3, 2)};
#endif
}

/// Whether any lane of a lane-mask vector (I8, S16) is nonzero.
template <class V>
requires(sizeof(V) == 32) inline bool any(const V& v) {
#if defined(__AVX2__)
  const auto q = reinterpret_cast<__m256i>(v);
  return !_mm256_testz_si256(q, q);
#elif defined(__aarch64__)
  return vmaxvq_u32(reinterpret_cast<uint32x4_t>(v.lo | v.hi)) != 0;
#else
  return _mm_movemask_epi8(reinterpret_cast<__m128i>(v.lo | v.hi)) != 0;
#endif
}

/// Whether every lane of a lane-mask vector (I8, S16) is set (-1).
template <class V>
requires(sizeof(V) == 32) inline bool all(const V& v) {
#if defined(__AVX2__)
  const auto q = reinterpret_cast<__m256i>(v);
  return _mm256_testc_si256(q, _mm256_set1_epi32(-1)) != 0;
#elif defined(__aarch64__)
  return vminvq_u32(reinterpret_cast<uint32x4_t>(v.lo & v.hi)) == 0xffffffffu;
#else
  return _mm_movemask_epi8(reinterpret_cast<__m128i>(v.lo & v.hi)) == 0xffff;
#endif
}

/// The lanes of sixteen raw values as signed 16-bit values (the same bits).
inline S16 as_signed(const U16& v) {
#if defined(__AVX2__)
  return reinterpret_cast<S16>(v);
#else
  return {reinterpret_cast<M8>(v.lo), reinterpret_cast<M8>(v.hi)};
#endif
}

/// Eight raw values from p as floats (exact: integers below 2^24).
inline void floats_from_raw(const std::uint16_t* p, V8& out) {
#if defined(__AVX2__)
  out = _mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p))));
#elif defined(__aarch64__)
  const uint16x8_t q = vld1q_u16(p);
  out = {vcvtq_f32_u32(vmovl_u16(vget_low_u16(q))), vcvtq_f32_u32(vmovl_high_u16(q))};
#else
  const __m128i q = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p)), zero = _mm_setzero_si128();
  out = {_mm_cvtepi32_ps(_mm_unpacklo_epi16(q, zero)), _mm_cvtepi32_ps(_mm_unpackhi_epi16(q, zero))};
#endif
}

/// Lane masks as eight bits: bit k set where lane k is true (movemask on x86, one NEON sum on ARM).
inline std::uint32_t bits_from_lanes(const I8& lanes) {
#if defined(__AVX2__)
  return static_cast<std::uint32_t>(_mm256_movemask_ps(reinterpret_cast<__m256>(lanes)));
#elif defined(__aarch64__)
  // the eight masks narrowed to 16 bits (one uzp1), each kept as its bit's weight, summed across
  const uint16x8_t w = {1, 2, 4, 8, 16, 32, 64, 128};
  const uint16x8_t m = vuzp1q_u16(vreinterpretq_u16_s32(lanes.lo), vreinterpretq_u16_s32(lanes.hi));
  return vaddvq_u16(vandq_u16(m, w));
#else
  // the two halves' masks packed to eight 16-bit masks (saturating keeps 0 and -1), one byte movemask: every
  // lane's bit twice
  const __m128i packed =
      _mm_packs_epi32(reinterpret_cast<__m128i>(lanes.lo), reinterpret_cast<__m128i>(lanes.hi));
  return static_cast<std::uint32_t>(_mm_movemask_epi8(_mm_packs_epi16(packed, packed))) & 0xffu;
#endif
}

/// The 32 lanes of two sixteen-lane masks as bits: a's lanes in bits 0-15, b's in bits 16-31.
inline std::uint32_t bits_from_lanes(const S16& a, const S16& b) {
#if defined(__AVX2__)
  // the byte pack works per 128-bit half: a lo, b lo, a hi, b hi; the 64-bit permute restores the order
  const __m256i packed = _mm256_packs_epi16(reinterpret_cast<__m256i>(a), reinterpret_cast<__m256i>(b));
  return static_cast<std::uint32_t>(_mm256_movemask_epi8(_mm256_permute4x64_epi64(packed, 0xd8)));
#elif defined(__aarch64__)
  // the masks narrowed to bytes (uzp1), each kept as its bit's weight, summed in pairs three times: byte k
  // of the result holds lanes 8 k to 8 k + 7
  const uint8x16_t w = {1, 2, 4, 8, 16, 32, 64, 128, 1, 2, 4, 8, 16, 32, 64, 128};
  const uint8x16_t ma = vandq_u8(vuzp1q_u8(vreinterpretq_u8_s16(a.lo), vreinterpretq_u8_s16(a.hi)), w);
  const uint8x16_t mb = vandq_u8(vuzp1q_u8(vreinterpretq_u8_s16(b.lo), vreinterpretq_u8_s16(b.hi)), w);
  uint8x16_t sum = vpaddq_u8(ma, mb);
  sum = vpaddq_u8(sum, sum);
  sum = vpaddq_u8(sum, sum);
  return vgetq_lane_u32(vreinterpretq_u32_u8(sum), 0);
#else
  const auto bytes = [](const S16& m) {
    return static_cast<std::uint32_t>(
        _mm_movemask_epi8(_mm_packs_epi16(reinterpret_cast<__m128i>(m.lo), reinterpret_cast<__m128i>(m.hi))));
  };
  return bytes(a) | (bytes(b) << 16);
#endif
}

/// Eight bits (bit k = lane k) as lane masks.
inline void lanes_from_bits(std::uint32_t bits, I8& out) {
  const I8 weight = {1, 2, 4, 8, 16, 32, 64, 128};
  out = ((weight & static_cast<std::int32_t>(bits)) == weight);
}

/// The number of set bits of an eight-bit value (popcount where the CPU has one; a nibble table on the
/// x86-64 baseline, which has none and would call a library routine).
inline int count_bits8(std::uint32_t bits) {
#if defined(__POPCNT__) || defined(__aarch64__)
  return std::popcount(bits & 0xffu);
#else
  constexpr std::uint64_t kNibbles = 0x4332322132212110ull;  // the counts of 15 .. 0, four bits each
  const auto nibble = [](std::uint32_t n) { return static_cast<int>((kNibbles >> (4 * n)) & 15u); };
  return nibble(bits & 15u) + nibble((bits >> 4) & 15u);
#endif
}

/// Eight bits as eight mask bytes 0 / 1 in a little-endian word (bit k to byte k).
inline std::uint64_t bytes_from_bits(std::uint32_t bits) {
#if defined(__AVX2__) && defined(__BMI2__)
  return _pdep_u64(bits, 0x0101010101010101ull);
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
