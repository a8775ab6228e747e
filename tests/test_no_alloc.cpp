// Proves that Pipeline::process does not allocate: operator new is counted around frames busier than warm-up.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <random>
#include <vector>

#include "kp/dump_reader.hpp"
#include "kp/pipeline.hpp"
#include "kp/scene_render.hpp"

namespace {
std::atomic<long> g_allocations{0};
}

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

  {  // the counter sees allocations
    const long c0 = g_allocations.load();
    std::vector<int> probe(100);
    EXPECT_EQ(g_allocations.load() - c0, 1);
  }
  Pipeline p{Config{}};
  for (int k = 0; k < 3; ++k) p.process(quiet.data(), 0, demo.pose);  // warm-up on an empty field
  const long before = g_allocations.load();
  std::size_t found = 0;
  for (int k = 0; k < 3; ++k) {
    found += p.process(busy.data(), 0, demo.pose).count;
    found += p.process(real.data(), 0, std::nullopt).count;
    found += p.process(busy.data(), 0, std::nullopt).count;
  }
  const long during = g_allocations.load() - before;
  EXPECT_GT(found, 30u);  // the frames were busy
  EXPECT_EQ(during, 0) << "heap allocations in steady-state frames";
}

}  // namespace
}  // namespace kp
