// Instruction counting harness: runs the whole frame and each stage of the speed frames between markers that
// an instruction counter reads: callgrind's collection toggles and dumps (under valgrind --tool=callgrind
// --collect-atstart=no), and the marker system calls of tests/speed/qemu_icount.c (under qemu-user with
// that plugin). Prints which marker id is which frame and stage as JSON; tests/speed/icount.py turns the
// counter's output into instructions per frame.
//   kp_icount [--count N] [--only NAME[,NAME...]] [--real-dir DIR]
#include <sys/syscall.h>
#include <unistd.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#else
#define CALLGRIND_TOGGLE_COLLECT
#define CALLGRIND_DUMP_STATS_AT(name) (void)(name)
#endif

#include "kp/can_encoder.hpp"
#include "kp/pipeline.hpp"
#include "kp/simd.hpp"
#include "speed_frames.hpp"

namespace kp {
namespace {

constexpr long kMarkerSyscall = 0x4b50;  // tests/speed/qemu_icount.c: ENOSYS everywhere else
constexpr const char* kWhat[] = {"frame", "floor", "filter", "label", "classify", "can"};
constexpr int kWhatCount = 6;

/// A frame with the pipeline's own intermediate results, to run single stages on.
struct Counted {
  SpeedFrame frame;
  std::unique_ptr<Pipeline> pipeline;
  std::vector<MaskRow> bits;
  VertexImage vertices;
  FloorPlane floor;
};

/// Runs body count times between the two markers of id (and the callgrind dump named name).
template <class F>
void between_markers(long id, const std::string& name, int count, F&& body) {
  syscall(kMarkerSyscall, 1L, id);
  CALLGRIND_TOGGLE_COLLECT;
  for (int k = 0; k < count; ++k) body();
  CALLGRIND_TOGGLE_COLLECT;
  syscall(kMarkerSyscall, 2L, id);
  CALLGRIND_DUMP_STATS_AT(name.c_str());
}

/// The whole frame (pipeline and CAN frames) and each stage of one frame, count times each.
void count_frame(Counted& c, long index, int count) {
  Pipeline& pl = *c.pipeline;
  const Config& cfg = c.frame.cfg;
  const CanEncoder enc(cfg.can);
  std::array<kp_can_frame, kMaxCanFramesPerFrame> out{};
  std::vector<std::uint8_t> mask(kPixels);
  VertexImage vertices;
  std::vector<MaskRow> bits(kHeight);
  FloorFitter floor(cfg.floor);
  Labeler labeler(cfg.label, cfg.device.depth_scale_cm);
  Classifier classifier(cfg.classify, cfg.device.depth_scale_cm, cfg.label.max_clusters);
  std::array<Detection, kMaxDetections> dets{};
  ClassifyStats st;
  const std::uint16_t* raw = c.frame.raw.data();
  const auto run = [&](int what, auto&& body) {
    between_markers(index * 8 + what, c.frame.name + "/" + kWhat[what], count, body);
  };
  run(0, [&] { enc.encode_frame(pl.process(raw, 0, c.frame.pose), CanFrameInfo{}, out); });
  run(1, [&] { (void)floor.fit(raw, pl.model(), pl.rays()); });
  run(2, [&] {
    (void)filter_field({raw, pl.model(), pl.rays(), c.floor, c.frame.pose}, cfg.field,
                       {bits.data(), vertices, mask.data()});
  });
  run(3, [&] { labeler.label(c.bits.data(), c.vertices); });
  const Labeler& l = pl.labeler();
  run(4, [&] { (void)classifier.classify(l.runs(), l.clusters(), c.vertices, c.frame.pose, dets, st); });
  const FrameResult& r = pl.process(raw, 0, c.frame.pose);
  run(5, [&] { (void)enc.encode_frame(r, CanFrameInfo{}, out); });
}

int count_all(const std::string& real_dir, const std::string& only, int count) {
  std::vector<SpeedFrame> frames = speed_frames(real_dir, KP_CONFIG_DIR, only);
  // (count_all's own address lets a profile of run-time addresses be mapped to the binary's symbols)
  std::printf("{\"count\": %d, \"kernels\": \"%s\", \"anchor\": \"%#jx\", \"markers\": {", count,
              simd::active_kernels(),
              static_cast<std::uintmax_t>(reinterpret_cast<std::uintptr_t>(&count_all)));
  for (std::size_t i = 0; i < frames.size(); ++i) {
    Counted c;
    c.frame = std::move(frames[i]);
    c.pipeline = std::make_unique<Pipeline>(c.frame.cfg);
    for (int k = 0; k < 3; ++k) c.floor = c.pipeline->process(c.frame.raw.data(), 0, c.frame.pose).floor;
    c.bits.assign(c.pipeline->mask_bits(), c.pipeline->mask_bits() + kHeight);
    c.vertices = c.pipeline->vertices();
    count_frame(c, static_cast<long>(i), count);
    for (int w = 0; w < kWhatCount; ++w) {
      std::printf("%s\"%ld\": [\"%s\", \"%s\"]", i + w ? ", " : "", static_cast<long>(i) * 8 + w,
                  c.frame.name.c_str(), kWhat[w]);
    }
  }
  std::printf("}}\n");
  return frames.empty() ? 1 : 0;
}

}  // namespace
}  // namespace kp

int main(int argc, char** argv) {
  std::string real_dir = KP_REAL_KINECT_DIR, only;
  int count = 10;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--count") {
      count = std::max(1, std::atoi(argv[i + 1]));
    } else if (a == "--only") {
      only = argv[i + 1];
    } else if (a == "--real-dir") {
      real_dir = argv[i + 1];
    } else {
      std::fprintf(stderr, "kp_icount: unknown argument %s\n", argv[i]);
      return 2;
    }
  }
  try {
    return kp::count_all(real_dir, only, count);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kp_icount: %s\n", e.what());
    return 2;
  }
}
