// Speed benchmark (issue 5): every stage and the whole frame against PCL and OpenCV on the same frames and
// mask.
//
// Each benchmark runs a fixed number of frames and reports the median and 99th percentile of the per-frame
// times (microseconds) as counters. With --callgrind NAME[,NAME...|all] it instead runs the whole frame
// --callgrind-count times per named frame with callgrind's collection switched on only around the frame call,
// and dumps callgrind's counts after each frame's runs under the frame's name (run it under
// valgrind --tool=callgrind --collect-atstart=no).
#include <benchmark/benchmark.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/euclidean_cluster_comparator.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/organized_connected_component_segmentation.h>
#include <valgrind/callgrind.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "kp/can_encoder.hpp"
#include "kp/pipeline.hpp"
#include "speed_frames.hpp"

namespace kp {
namespace {

using Clock = std::chrono::steady_clock;

/// Frames used by every benchmark, with the pipeline's own intermediate results to feed single stages.
struct Prepared {
  SpeedFrame frame;
  std::unique_ptr<Pipeline> pipeline;
  std::vector<std::uint8_t> mask;
  std::vector<Vertex> vertices;
  FloorPlane floor;
  std::uint32_t mask_pixels = 0;
};

std::vector<Prepared>& prepared() {
  static std::vector<Prepared> all;
  return all;
}

/// Times each iteration; reports median and p99 (us) and lets Google Benchmark use the same times.
template <class F>
void timed(benchmark::State& state, F&& body) {
  std::vector<double> us;
  us.reserve(static_cast<std::size_t>(state.max_iterations));
  for (auto _ : state) {
    const auto t0 = Clock::now();
    body();
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    state.SetIterationTime(s);
    us.push_back(s * 1e6);
  }
  std::sort(us.begin(), us.end());
  const auto at = [&](double q) {
    return us[std::min(us.size() - 1, static_cast<std::size_t>(q * us.size()))];
  };
  state.counters["median_us"] = at(0.5);
  state.counters["p99_us"] = at(0.99);
}

// --- ours -------------------------------------------------------------------------------------------------

void whole_frame(benchmark::State& state, const Prepared& p) {
  Pipeline& pl = *p.pipeline;
  const CanEncoder enc(p.frame.cfg.can);
  std::array<kp_can_frame, kMaxCanFramesPerFrame> out{};
  std::size_t sent = 0, dets = 0;
  timed(state, [&] {
    const FrameResult& r = pl.process(p.frame.raw.data(), 0, p.frame.pose);
    sent = enc.encode_frame(r, CanFrameInfo{}, out);
    dets = r.count;
    benchmark::DoNotOptimize(out.data());
  });
  state.counters["detections"] = static_cast<double>(dets);
  state.counters["can_frames"] = static_cast<double>(sent);
  state.counters["mask_pixels"] = p.mask_pixels;
}

void stage_floor(benchmark::State& state, const Prepared& p) {
  FloorFitter f(p.frame.cfg.floor);
  const Pipeline& pl = *p.pipeline;
  timed(state, [&] { benchmark::DoNotOptimize(f.fit(p.frame.raw.data(), pl.model(), pl.rays())); });
}

void stage_filter(benchmark::State& state, const Prepared& p) {
  const Pipeline& pl = *p.pipeline;
  std::vector<std::uint8_t> mask(kPixels);
  std::vector<Vertex> vertices(kPixels);
  FilterStats st;
  timed(state, [&] {
    st = filter_field(p.frame.raw.data(), pl.model(), pl.rays(), p.floor, p.frame.cfg.field, p.frame.pose,
                      mask.data(), vertices.data());
    benchmark::DoNotOptimize(st);
  });
  state.counters["valid_px"] = st.valid_depth;
  state.counters["in_height_px"] = st.in_height;
  state.counters["mask_px"] = st.kept;
}

void stage_label(benchmark::State& state, const Prepared& p) {
  Labeler l(p.frame.cfg.label, p.frame.cfg.device.depth_scale_cm);
  timed(state, [&] {
    l.label(p.mask.data(), p.vertices.data());
    benchmark::DoNotOptimize(l.clusters().data());
  });
  state.counters["clusters"] = static_cast<double>(l.clusters().size());
}

void stage_classify(benchmark::State& state, const Prepared& p) {
  const Labeler& l = p.pipeline->labeler();
  Classifier c(p.frame.cfg.classify, p.frame.cfg.device.depth_scale_cm, p.frame.cfg.label.max_clusters);
  std::array<Detection, kMaxDetections> dets{};
  ClassifyStats st;
  timed(state, [&] {
    benchmark::DoNotOptimize(c.classify(l.runs(), l.clusters(), p.vertices.data(), p.frame.pose, dets, st));
  });
}

void stage_can(benchmark::State& state, const Prepared& p) {
  const CanEncoder enc(p.frame.cfg.can);
  std::array<kp_can_frame, kMaxCanFramesPerFrame> out{};
  const FrameResult& r = p.pipeline->process(p.frame.raw.data(), 0, p.frame.pose);
  timed(state, [&] { benchmark::DoNotOptimize(enc.encode_frame(r, CanFrameInfo{}, out)); });
}

// --- peers on the same mask -------------------------------------------------------------------------------

void opencv_cc(benchmark::State& state, const Prepared& p, int connectivity) {
  const cv::Mat mask(kHeight, kWidth, CV_8U, const_cast<std::uint8_t*>(p.mask.data()));
  cv::Mat labels(kHeight, kWidth, CV_32S);
  int n = 0;
  timed(state, [&] { n = cv::connectedComponents(mask, labels, connectivity, CV_32S, cv::CCL_SPAGHETTI); });
  state.counters["clusters"] = n - 1;
}

/// The mask's vertices as an organised cloud in metres (NaN elsewhere).
pcl::PointCloud<pcl::PointXYZ>::Ptr organised_cloud(const Prepared& p) {
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>(kWidth, kHeight);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int i = 0; i < kPixels; ++i) {
    const Vertex& v = p.vertices[static_cast<std::size_t>(i)];
    (*cloud)[static_cast<std::size_t>(i)] =
        p.mask[static_cast<std::size_t>(i)] ? pcl::PointXYZ(v.x_mm * 1e-3f, v.y_mm * 1e-3f, v.h_mm * 1e-3f)
                                            : pcl::PointXYZ(nan, nan, nan);
  }
  cloud->is_dense = false;
  return cloud;
}

void pcl_organised(benchmark::State& state, const Prepared& p) {
  const auto cloud = organised_cloud(p);
  auto cmp = std::make_shared<pcl::EuclideanClusterComparator<pcl::PointXYZ, pcl::Label>>();
  cmp->setInputCloud(cloud);
  cmp->setDistanceThreshold(0.02f, false);
  pcl::OrganizedConnectedComponentSegmentation<pcl::PointXYZ, pcl::Label> seg(cmp);
  seg.setInputCloud(cloud);
  std::size_t n = 0;
  timed(state, [&] {
    pcl::PointCloud<pcl::Label> labels;  // fresh outputs each frame (segment() does not reset old ones)
    std::vector<pcl::PointIndices> indices;
    seg.segment(labels, indices);
    n = indices.size();
  });
  state.counters["clusters"] = static_cast<double>(n);
}

void pcl_euclidean(benchmark::State& state, const Prepared& p) {
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (int i = 0; i < kPixels; ++i) {
    const Vertex& v = p.vertices[static_cast<std::size_t>(i)];
    if (p.mask[static_cast<std::size_t>(i)])
      cloud->push_back({v.x_mm * 1e-3f, v.y_mm * 1e-3f, v.h_mm * 1e-3f});
  }
  std::size_t n = 0;
  timed(state, [&] {
    auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
    tree->setInputCloud(cloud);
    pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
    ec.setClusterTolerance(0.02);
    ec.setMinClusterSize(1);
    ec.setSearchMethod(tree);
    ec.setInputCloud(cloud);
    std::vector<pcl::PointIndices> clusters;
    ec.extract(clusters);
    n = clusters.size();
  });
  state.counters["clusters"] = static_cast<double>(n);
}

void prepare(const std::string& real_dir, const std::string& config_dir, const std::string& only) {
  for (SpeedFrame& f : speed_frames(real_dir, config_dir, only)) {
    Prepared p;
    p.frame = std::move(f);
    p.pipeline = std::make_unique<Pipeline>(p.frame.cfg);
    const FrameResult& r = p.pipeline->process(p.frame.raw.data(), 0, p.frame.pose);
    p.floor = r.floor;
    p.mask.assign(p.pipeline->mask(), p.pipeline->mask() + kPixels);
    p.vertices.assign(p.pipeline->vertices(), p.pipeline->vertices() + kPixels);
    p.mask_pixels = r.filter.kept;
    prepared().push_back(std::move(p));
  }
}

void register_all(int frames) {
  for (const Prepared& p : prepared()) {
    const std::string& n = p.frame.name;
    const auto add = [&](const std::string& what, auto fn, int iterations) {
      benchmark::RegisterBenchmark((what + "/" + n).c_str(), [&p, fn](benchmark::State& s) { fn(s, p); })
          ->UseManualTime()
          ->Unit(benchmark::kMicrosecond)
          ->Iterations(iterations);
    };
    add("frame", whole_frame, frames);
    add("stage.floor", stage_floor, frames);
    add("stage.filter", stage_filter, frames);
    add("stage.label", stage_label, frames);
    add("stage.classify", stage_classify, frames);
    add("stage.can", stage_can, frames);
    add(
        "peer.opencv_spaghetti", [](benchmark::State& s, const Prepared& q) { opencv_cc(s, q, 8); }, frames);
    add(
        "peer.opencv_spaghetti4c", [](benchmark::State& s, const Prepared& q) { opencv_cc(s, q, 4); },
        frames);
    add("peer.pcl_organized_cc", pcl_organised, std::max(3, frames / 3));
    if (n == "sim-paper-pawns" || n == "real-bugarena") add("peer.pcl_euclidean", pcl_euclidean, 2);
  }
}

int callgrind(int count) {
  int done = 0;
  for (const Prepared& p : prepared()) {
    Pipeline& pl = *p.pipeline;
    const CanEncoder enc(p.frame.cfg.can);
    std::array<kp_can_frame, kMaxCanFramesPerFrame> out{};
    for (int k = 0; k < 3; ++k) pl.process(p.frame.raw.data(), 0, p.frame.pose);  // warm-up, not counted
    for (int k = 0; k < count; ++k) {
      CALLGRIND_TOGGLE_COLLECT;
      const FrameResult& r = pl.process(p.frame.raw.data(), 0, p.frame.pose);
      enc.encode_frame(r, CanFrameInfo{}, out);
      CALLGRIND_TOGGLE_COLLECT;
    }
    CALLGRIND_DUMP_STATS_AT(p.frame.name.c_str());
    ++done;
  }
  std::printf("{\"frames_per_scene\": %d, \"scenes\": %d}\n", count, done);
  return done > 0 ? 0 : 1;
}

}  // namespace
}  // namespace kp

int main(int argc, char** argv) {
  std::string real_dir = KP_REAL_KINECT_DIR, config_dir = KP_CONFIG_DIR, cg;
  int frames = 300, cg_count = 20;
  std::vector<char*> rest{argv[0]};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc) {
      frames = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--callgrind" && i + 1 < argc) {
      cg = argv[++i];
    } else if (a == "--callgrind-count" && i + 1 < argc) {
      cg_count = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--real-dir" && i + 1 < argc) {
      real_dir = argv[++i];
    } else {
      rest.push_back(argv[i]);
    }
  }
  cv::setNumThreads(1);  // one core, like ours
  try {
    kp::prepare(real_dir, config_dir, cg == "all" ? "" : cg);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kp_speed: %s\n", e.what());
    return 2;
  }
  if (!cg.empty()) return kp::callgrind(cg_count);
  kp::register_all(frames);
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  if (benchmark::ReportUnrecognizedArguments(n, rest.data())) return 2;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
