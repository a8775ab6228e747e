// The run-time choice between a dispatching build's baseline stages and their AVX2 copy.
#include <cstdlib>
#include <cstring>

#include "kp/simd.hpp"

namespace kp::simd {

bool avx2_wanted(const char* kp_simd, bool cpu_has_x86_64_v3) {
  return cpu_has_x86_64_v3 && !(kp_simd && std::strcmp(kp_simd, "baseline") == 0);
}

bool cpu_has_x86_64_v3() {
#if defined(__x86_64__)
  __builtin_cpu_init();
#if defined(__clang__)  // (clang, for clang-tidy, names no ISA level: the level's vector features)
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("bmi2");
#else
  return __builtin_cpu_supports("x86-64-v3") > 0;
#endif
#else
  return false;
#endif
}

bool dispatching() {
#if defined(KP_SIMD_DISPATCH)
  return true;
#else
  return false;
#endif
}

bool avx2_active() {
#if defined(KP_SIMD_DISPATCH)
  static const bool active = avx2_wanted(std::getenv("KP_SIMD"), cpu_has_x86_64_v3());
  return active;
#else
  return false;
#endif
}

const char* active_kernels() {
  return avx2_active() ? "avx2" : kernel_name();
}

}  // namespace kp::simd
