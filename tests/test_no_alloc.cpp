// Proves that Pipeline::process does not allocate: operator new and malloc are counted around frames busier
// than the warm-up ones.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <random>
#include <vector>

#include "kp/config.hpp"
#include "kp/dump_reader.hpp"
#include "kp/pipeline.hpp"
#include "kp/scene_render.hpp"

namespace {
std::atomic<long> g_allocations{0};
std::atomic<long> g_mallocs{0};
}  // namespace

// C allocations too (libraries may call malloc directly): glibc's own entry points do the work. Under
// AddressSanitizer or ThreadSanitizer, which own malloc, only operator new is counted.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define KP_COUNT_MALLOC 0
#else
#define KP_COUNT_MALLOC 1
extern "C" {
// glibc's own allocator entry points, which the counting malloc below forwards to
void* __libc_malloc(std::size_t n);                    // NOLINT(bugprone-reserved-identifier): glibc's name
void* __libc_calloc(std::size_t n, std::size_t size);  // NOLINT(bugprone-reserved-identifier): glibc's name
void* __libc_realloc(void* p, std::size_t n);          // NOLINT(bugprone-reserved-identifier): glibc's name
void* malloc(std::size_t n) {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) {
  g_mallocs.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
}
#endif

// The replacements below pair malloc with free on purpose; GCC cannot see that once they are inlined.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  return operator new(n);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}

namespace kp {
namespace {

TEST(NoAllocation, SteadyStateFramesDoNotAllocate) {
  std::vector<std::uint16_t> quiet(kPixels), busy(kPixels), real(kPixels);
  Scene empty;
  empty.pose = {1500, 150, 1.5707963f};
  std::mt19937 rng(1);
  render_depth(empty, quiet.data(), rng);
  Scene demo = demo_scene(1);
  for (int k = 0; k < 8; ++k) add_element(demo, ElementClass::kPawn, 700.0f + 200.0f * k, 700.0f);
  render_depth(demo, busy.data(), rng);
  DumpReader r;
  std::string err;
  ASSERT_TRUE(r.open(std::string(KP_REAL_KINECT_DIR) + "/bugarena-2012-03-30_14-14-43", err)) << err;
  ASSERT_TRUE(DumpReader::read_depth(r.entries()[0], real.data(), err)) << err;

  {  // the counters see allocations
    const long c0 = g_allocations.load(), m0 = g_mallocs.load();
    std::vector<int> probe(100);
    void* volatile c = std::malloc(64);
    std::free(c);
    EXPECT_EQ(g_allocations.load() - c0, 1);
    if (KP_COUNT_MALLOC) {
      EXPECT_EQ(g_mallocs.load() - m0, 2);  // operator new's malloc and the direct one
    }
  }
  Pipeline p{Config{}};
  for (int k = 0; k < 3; ++k) p.process(quiet.data(), 0, demo.pose);  // warm-up on an empty field
  const long before = g_allocations.load(), mallocs_before = g_mallocs.load();
  std::size_t found = 0;
  for (int k = 0; k < 3; ++k) {
    found += p.process(busy.data(), 0, demo.pose).count;
    found += p.process(real.data(), 0, std::nullopt).count;
    found += p.process(busy.data(), 0, std::nullopt).count;
  }
  const long during = g_allocations.load() - before;
  const long mallocs = g_mallocs.load() - mallocs_before;
  EXPECT_GT(found, 30u);  // the frames were busy
  EXPECT_EQ(during, 0) << "operator new calls in steady-state frames";
  EXPECT_EQ(mallocs, 0) << "malloc/calloc/realloc calls in steady-state frames";
}

}  // namespace
}  // namespace kp
