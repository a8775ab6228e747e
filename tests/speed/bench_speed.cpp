// Speed benchmark: every stage and the whole frame against PCL and OpenCV on the same frames and
// mask.
//
// Each benchmark runs a fixed number of frames and reports the median and 99th percentile of the per-frame
// times (microseconds) as counters. Instruction counts come from kp_icount (icount.cpp).
#include <benchmark/benchmark.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/euclidean_cluster_comparator.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/organized_connected_component_segmentation.h>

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
  std::vector<MaskRow> bits;
  VertexImage vertices;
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
  std::array<std::vector<double>, 4> in_frame;  // the pipeline's own stage times (us) inside the frame
  timed(state, [&] {
    const FrameResult& r = pl.process(p.frame.raw.data(), 0, p.frame.pose);
    sent = enc.encode_frame(r, CanFrameInfo{}, out);
    dets = r.count;
    benchmark::DoNotOptimize(out.data());
    in_frame[0].push_back(r.timing.floor_us);
    in_frame[1].push_back(r.timing.filter_us);
    in_frame[2].push_back(r.timing.label_us);
    in_frame[3].push_back(r.timing.classify_us);
  });
  const char* names[] = {"in_frame_floor_us", "in_frame_filter_us", "in_frame_label_us",
                         "in_frame_classify_us"};
  for (std::size_t k = 0; k < in_frame.size(); ++k) {
    std::sort(in_frame[k].begin(), in_frame[k].end());
    if (!in_frame[k].empty()) state.counters[names[k]] = in_frame[k][in_frame[k].size() / 2];
  }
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
  VertexImage vertices;
  std::vector<MaskRow> bits(kHeight);
  FilterStats st;
  timed(state, [&] {
    st = filter_field({p.frame.raw.data(), pl.model(), pl.rays(), p.floor, p.frame.pose}, p.frame.cfg.field,
                      {bits.data(), vertices, mask.data()});
    benchmark::DoNotOptimize(st);
  });
  state.counters["valid_px"] = st.valid_depth;
  state.counters["in_height_px"] = st.in_height;
  state.counters["mask_px"] = st.kept;
}

void stage_label(benchmark::State& state, const Prepared& p) {
  Labeler l(p.frame.cfg.label, p.frame.cfg.device.depth_scale_cm);
  timed(state, [&] {
    l.label(p.bits.data(), p.vertices);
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
    benchmark::DoNotOptimize(c.classify(l.runs(), l.clusters(), p.vertices, p.frame.pose, dets, st));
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
    const Vertex v = p.vertices.at(i);
    (*cloud)[static_cast<std::size_t>(i)] =
        p.mask[static_cast<std::size_t>(i)] ? pcl::PointXYZ(v.x_mm * 1e-3f, v.y_mm * 1e-3f, v.h_mm * 1e-3f)
                                            : pcl::PointXYZ(nan, nan, nan);
  }
  cloud->is_dense = false;
  return cloud;
}

/// PCL's organised connected components with the Euclidean comparator (2 cm) over the frame's mask.
struct PclOrganised {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud;
  std::shared_ptr<pcl::EuclideanClusterComparator<pcl::PointXYZ, pcl::Label>> cmp;
  pcl::OrganizedConnectedComponentSegmentation<pcl::PointXYZ, pcl::Label> seg;
  explicit PclOrganised(const Prepared& p)
      : cloud(organised_cloud(p)),
        cmp(std::make_shared<pcl::EuclideanClusterComparator<pcl::PointXYZ, pcl::Label>>()),
        seg(cmp) {
    cmp->setInputCloud(cloud);
    cmp->setDistanceThreshold(0.02f, false);
    seg.setInputCloud(cloud);
  }
  /// One labelling; returns the clusters found.
  std::size_t segment() {
    pcl::PointCloud<pcl::Label> labels;  // fresh outputs each frame (segment() does not reset old ones)
    std::vector<pcl::PointIndices> indices;
    seg.segment(labels, indices);
    return indices.size();
  }
};

void pcl_organised(benchmark::State& state, const Prepared& p) {
  PclOrganised occ(p);
  std::size_t n = 0;
  timed(state, [&] { n = occ.segment(); });
  state.counters["clusters"] = static_cast<double>(n);
}

/// The mask's vertices as an unorganised cloud in metres.
pcl::PointCloud<pcl::PointXYZ>::Ptr euclidean_cloud(const Prepared& p) {
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (int i = 0; i < kPixels; ++i) {
    const Vertex v = p.vertices.at(i);
    if (p.mask[static_cast<std::size_t>(i)])
      cloud->push_back({v.x_mm * 1e-3f, v.y_mm * 1e-3f, v.h_mm * 1e-3f});
  }
  return cloud;
}

/// PCL's Euclidean cluster extraction (KdTree, 2 cm) from scratch; returns the clusters found.
std::size_t euclidean_clusters(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud) {
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  tree->setInputCloud(cloud);
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(0.02);
  ec.setMinClusterSize(1);
  ec.setSearchMethod(tree);
  ec.setInputCloud(cloud);
  std::vector<pcl::PointIndices> clusters;
  ec.extract(clusters);
  return clusters.size();
}

void pcl_euclidean(benchmark::State& state, const Prepared& p) {
  const auto cloud = euclidean_cloud(p);
  std::size_t n = 0;
  timed(state, [&] { n = euclidean_clusters(cloud); });
  state.counters["clusters"] = static_cast<double>(n);
}

// --- side by side ----------------------------------------------------------------------------------------
// The machine's speed drifts by tens of percent within seconds here, so a ratio of two medians taken one
// after the other can be off by as much. A pair runs both bodies in each iteration, alternating which goes
// first, and reports the median of the per-iteration ratios b / a (and each side's median, us).

template <class A, class B>
void paired(benchmark::State& state, A&& a, B&& b) {
  std::vector<double> ta, tb, ratio;
  const auto n = static_cast<std::size_t>(state.max_iterations);
  ta.reserve(n);
  tb.reserve(n);
  ratio.reserve(n);
  const auto time = [](auto&& body) {
    const auto t0 = Clock::now();
    body();
    return std::chrono::duration<double>(Clock::now() - t0).count() * 1e6;
  };
  bool a_first = true;
  for (auto _ : state) {
    double us_a = 0, us_b = 0;
    if (a_first) {
      us_a = time(a);
      us_b = time(b);
    } else {
      us_b = time(b);
      us_a = time(a);
    }
    a_first = !a_first;
    state.SetIterationTime((us_a + us_b) * 1e-6);
    ta.push_back(us_a);
    tb.push_back(us_b);
    ratio.push_back(us_b / us_a);
  }
  const auto median = [](std::vector<double>& v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  state.counters["a_median_us"] = median(ta);
  state.counters["b_median_us"] = median(tb);
  state.counters["ratio_median"] = median(ratio);
}

struct Peers {
  cv::Mat mask, labels;
  explicit Peers(const Prepared& p)
      : mask(kHeight, kWidth, CV_8U, const_cast<std::uint8_t*>(p.mask.data())),
        labels(kHeight, kWidth, CV_32S) {}
  int spaghetti() { return cv::connectedComponents(mask, labels, 8, CV_32S, cv::CCL_SPAGHETTI); }
};

struct Ours {
  Pipeline& pl;
  const Prepared& p;
  CanEncoder enc;
  std::array<kp_can_frame, kMaxCanFramesPerFrame> out{};
  explicit Ours(const Prepared& q) : pl(*q.pipeline), p(q), enc(q.frame.cfg.can) {}
  void frame() {
    const FrameResult& r = pl.process(p.frame.raw.data(), 0, p.frame.pose);
    benchmark::DoNotOptimize(enc.encode_frame(r, CanFrameInfo{}, out));
  }
};

void pair_frame_spaghetti(benchmark::State& state, const Prepared& p) {
  Ours ours(p);
  Peers peers(p);
  paired(
      state, [&] { ours.frame(); }, [&] { benchmark::DoNotOptimize(peers.spaghetti()); });
}

void pair_label_spaghetti(benchmark::State& state, const Prepared& p) {
  Labeler l(p.frame.cfg.label, p.frame.cfg.device.depth_scale_cm);
  Peers peers(p);
  paired(
      state, [&] { l.label(p.bits.data(), p.vertices); },
      [&] { benchmark::DoNotOptimize(peers.spaghetti()); });
}

void pair_occ_label(benchmark::State& state, const Prepared& p) {
  Labeler l(p.frame.cfg.label, p.frame.cfg.device.depth_scale_cm);
  PclOrganised occ(p);
  paired(
      state, [&] { l.label(p.bits.data(), p.vertices); }, [&] { benchmark::DoNotOptimize(occ.segment()); });
}

// PCL's Euclidean clustering takes a few hundred milliseconds: each iteration times it once and our frame as
// the median of 32 runs, half right before it and half right after.
void pair_euclidean_frame(benchmark::State& state, const Prepared& p) {
  Ours ours(p);
  auto cloud = euclidean_cloud(p);
  std::vector<double> ratio, ours_us, theirs_us;
  const auto our_runs = [&](double* t, int n) {
    for (int k = 0; k < n; ++k) {
      const auto t0 = Clock::now();
      ours.frame();
      t[k] = std::chrono::duration<double>(Clock::now() - t0).count() * 1e6;
    }
  };
  for (auto _ : state) {
    std::array<double, 32> t{};
    our_runs(t.data(), 16);
    const auto t0 = Clock::now();
    benchmark::DoNotOptimize(euclidean_clusters(cloud));
    const double them = std::chrono::duration<double>(Clock::now() - t0).count() * 1e6;
    our_runs(t.data() + 16, 16);
    std::sort(t.begin(), t.end());
    const double us = 0.5 * (t[15] + t[16]);
    state.SetIterationTime(them * 1e-6);
    ours_us.push_back(us);
    theirs_us.push_back(them);
    ratio.push_back(them / us);
  }
  std::sort(ratio.begin(), ratio.end());
  std::sort(ours_us.begin(), ours_us.end());
  std::sort(theirs_us.begin(), theirs_us.end());
  state.counters["a_median_us"] = ours_us[ours_us.size() / 2];
  state.counters["b_median_us"] = theirs_us[theirs_us.size() / 2];
  state.counters["ratio_median"] = ratio[ratio.size() / 2];
}

void prepare(const std::string& real_dir, const std::string& config_dir) {
  for (SpeedFrame& f : speed_frames(real_dir, config_dir)) {
    Prepared p;
    p.frame = std::move(f);
    p.pipeline = std::make_unique<Pipeline>(p.frame.cfg);
    const FrameResult& r = p.pipeline->process(p.frame.raw.data(), 0, p.frame.pose);
    p.floor = r.floor;
    p.mask.assign(p.pipeline->mask(), p.pipeline->mask() + kPixels);
    p.bits.assign(p.pipeline->mask_bits(), p.pipeline->mask_bits() + kHeight);
    p.vertices = p.pipeline->vertices();
    p.mask_pixels = r.filter.kept;
    prepared().push_back(std::move(p));
  }
}

void register_all(int frames) {
  for (const Prepared& p : prepared()) {
    const std::string& n = p.frame.name;
    const auto add = [&](const std::string& what, auto fn, int iterations) {
      std::string full = what;
      full += '/';
      full += n;
      benchmark::RegisterBenchmark(full.c_str(), [&p, fn](benchmark::State& s) { fn(s, p); })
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
    add("pair.frame_vs_spaghetti", pair_frame_spaghetti, frames);
    add("pair.label_vs_spaghetti", pair_label_spaghetti, frames);
    add("pair.label_vs_pcl_organized_cc", pair_occ_label, std::max(3, frames / 3));
    if (n == "sim-paper-pawns" || n == "sim-demo" || n == "real-bugarena") {
      add("peer.pcl_euclidean", pcl_euclidean, 2);
      add("pair.frame_vs_pcl_euclidean", pair_euclidean_frame, 5);
    }
  }
}

}  // namespace
}  // namespace kp

int main(int argc, char** argv) {
  std::string real_dir = KP_REAL_KINECT_DIR, config_dir = KP_CONFIG_DIR;
  int frames = 300;
  std::vector<char*> rest{argv[0]};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc) {
      frames = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--real-dir" && i + 1 < argc) {
      real_dir = argv[++i];
    } else {
      rest.push_back(argv[i]);
    }
  }
  cv::setNumThreads(1);  // one core, like ours
  try {
    kp::prepare(real_dir, config_dir);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kp_speed: %s\n", e.what());
    return 2;
  }
  kp::register_all(frames);
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  if (benchmark::ReportUnrecognizedArguments(n, rest.data())) return 2;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
