// Stage 4: run-length encoding of the mask and union-find labelling with the 3D proximity test (paper 4.2).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "kp/types.hpp"

namespace kp {

/// Parameters of the labelling.
struct LabelConfig {
  double join_tolerance_mm =
      20.0;  ///< 4-neighbours join if they differ by at most this per axis (mm; paper: 2 cm)
  double join_tolerance_raw =
      2.0;                     ///< ... or by this many raw depth steps at their depth, if larger (raw units)
  int max_clusters = 4096;     ///< clusters kept per frame; more are counted as overflow (count)
  int stack_min_pixels = 20;   ///< parts smaller than this are not considered for stacking joins (px)
  double stack_gap_mm = 40.0;  ///< stacked parts: the upper starts within this of the lower's top (mm)
  double stack_margin_mm =
      60.0;  ///< stacked parts: upper centre within the lower footprint grown by this (mm)
};

/// A horizontal run of mask pixels whose neighbours all pass the 3D test; end is exclusive.
struct Run {
  std::uint16_t row = 0;    ///< image row (px)
  std::uint16_t begin = 0;  ///< first column (px)
  std::uint16_t end = 0;    ///< one past the last column (px)
  std::uint32_t label = 0;  ///< union-find parent during labelling, then the cluster index
};

/// Height above which a cluster's footprint is tracked separately (mm): above every pawn stack's top.
inline constexpr float kUpperHeightMm = 150.0f;

/// Statistics of one connected object.
struct Cluster {
  std::uint32_t pixels = 0;                       ///< mask pixels (px)
  double sum_x_mm = 0.0;                          ///< sum of x over pixels (mm)
  double sum_y_mm = 0.0;                          ///< sum of y over pixels (mm)
  float min_h_mm = 1e9f;                          ///< lowest vertex (mm)
  float max_h_mm = -1e9f;                         ///< highest vertex (mm)
  float min_x_mm = 1e9f, max_x_mm = -1e9f;        ///< footprint bounding box, robot frame (mm)
  float min_y_mm = 1e9f, max_y_mm = -1e9f;        ///< footprint bounding box, robot frame (mm)
  float nearest_x_mm = 0.0f;                      ///< vertex nearest to the robot origin (mm)
  float nearest_y_mm = 0.0f;                      ///< vertex nearest to the robot origin (mm)
  float nearest_d2 = 1e18f;                       ///< its squared horizontal distance (mm^2)
  float up_min_x_mm = 1e9f, up_max_x_mm = -1e9f;  ///< footprint of the vertices above kUpperHeightMm (mm)
  float up_min_y_mm = 1e9f, up_max_y_mm = -1e9f;  ///< (a robot is wide up there, a king's figure is not)
  float up_min_t = 1e9f, up_max_t = -1e9f;        ///< bearing tangent (y / x) range of the vertices above
                                                  ///< kUpperHeightMm that lie ahead (x > 1 mm)
  float upper_extent_mm() const {
    return up_max_x_mm < up_min_x_mm ? 0.0f : std::max(up_max_x_mm - up_min_x_mm, up_max_y_mm - up_min_y_mm);
  }
  /// Width above kUpperHeightMm across the line of sight (mm): from pixel directions, which depth noise
  /// hardly moves; 0 if nothing ahead is that high.
  float upper_width_mm() const {
    if (up_max_t < up_min_t) return 0.0f;
    return std::hypot(mean_x(), mean_y()) * (std::atan(up_max_t) - std::atan(up_min_t));
  }
  float mean_x() const { return pixels ? static_cast<float>(sum_x_mm / pixels) : 0.0f; }
  float mean_y() const { return pixels ? static_cast<float>(sum_y_mm / pixels) : 0.0f; }
  inline void add(const Vertex& p);
  void merge(const Cluster& o);
};

inline void Cluster::add(const Vertex& p) {
  ++pixels;
  sum_x_mm += p.x_mm;
  sum_y_mm += p.y_mm;
  min_h_mm = std::min(min_h_mm, p.h_mm);
  max_h_mm = std::max(max_h_mm, p.h_mm);
  min_x_mm = std::min(min_x_mm, p.x_mm);
  max_x_mm = std::max(max_x_mm, p.x_mm);
  min_y_mm = std::min(min_y_mm, p.y_mm);
  max_y_mm = std::max(max_y_mm, p.y_mm);
  const float d2 = p.x_mm * p.x_mm + p.y_mm * p.y_mm;
  if (d2 < nearest_d2) {
    nearest_d2 = d2;
    nearest_x_mm = p.x_mm;
    nearest_y_mm = p.y_mm;
  }
  if (p.h_mm > kUpperHeightMm) {
    up_min_x_mm = std::min(up_min_x_mm, p.x_mm);
    up_max_x_mm = std::max(up_max_x_mm, p.x_mm);
    up_min_y_mm = std::min(up_min_y_mm, p.y_mm);
    up_max_y_mm = std::max(up_max_y_mm, p.y_mm);
    if (p.x_mm > 1.0f) {
      const float t = p.y_mm / p.x_mm;
      up_min_t = std::min(up_min_t, t);
      up_max_t = std::max(up_max_t, t);
    }
  }
}

/// Groups the runs by cluster (a counting sort that keeps the run order within each cluster): cluster c's
/// runs are order[begin[c], begin[c + 1]), for c < nc; runs whose label take(label) refuses are left out
/// (take must refuse labels >= nc). begin holds nc + 1 entries, cursor nc, order one per run taken.
template <class Take>
void group_runs_by_cluster(std::span<const Run> runs, std::size_t nc, Take&& take, std::uint32_t* begin,
                           std::uint32_t* cursor, std::uint32_t* order) {
  std::fill(begin, begin + nc + 1, 0u);
  for (const Run& run : runs) {
    if (take(run.label)) ++begin[run.label + 1];
  }
  for (std::size_t c = 0; c < nc; ++c) {
    begin[c + 1] += begin[c];
    cursor[c] = begin[c];
  }
  for (std::size_t r = 0; r < runs.size(); ++r) {
    if (take(runs[r].label)) order[cursor[runs[r].label]++] = static_cast<std::uint32_t>(r);
  }
}

/// Labels one frame; all buffers are sized at construction.
class Labeler {
 public:
  Labeler(const LabelConfig& cfg, double depth_scale_cm);

  /// Labels the mask given as kHeight row bitsets; vertices are read for mask pixels only.
  void label(const MaskRow* bits, const VertexImage& vertices);
  /// label() as built for x86-64-v3 (the default x86 build's AVX2 copy; simd::avx2_active() picks it).
  void label_avx2(const MaskRow* bits, const VertexImage& vertices);
  /// The same for a mask of bytes (nonzero = mask pixel).
  void label(const std::uint8_t* mask, const VertexImage& vertices);

  std::span<const Run> runs() const { return {runs_.data(), nruns_}; }
  std::span<const Cluster> clusters() const { return {clusters_.data(), clusters_.size()}; }
  std::uint32_t stacked_joins() const { return stacked_joins_; }
  bool overflow() const { return overflow_; }

  /// Cluster index of the mask pixel (u, v), or -1 if it is not a mask pixel.
  int cluster_at(int u, int v) const;

  /// The 3D join test of two vertices (paper: at most 2 cm apart in each axis; widened with depth).
  bool close(const Vertex& a, const Vertex& b) const {
    const float d = a.depth_mm > b.depth_mm ? a.depth_mm : b.depth_mm;
    float tol = d * d * tol_raw_per_mm2_;
    if (tol < tol_mm_) tol = tol_mm_;
    const float dx = a.x_mm - b.x_mm, dy = a.y_mm - b.y_mm, dh = a.h_mm - b.h_mm;
    // no short circuit: three compares and two ands, no branch; a NaN fails like the chained form
    const int ok = int{std::fabs(dx) <= tol} & int{std::fabs(dy) <= tol} & int{std::fabs(dh) <= tol};
    return ok != 0;
  }

 private:
  /// Bit k: close(pixel i + k - 1, pixel i + k) for k = 0-7, from the vertex planes at pixel i (pixel i - 1
  /// must exist).
  std::uint64_t links8(const float* x, const float* y, const float* h, const float* depth) const;
  /// One row's runs (mask bits and links as bitsets), appended to runs_.
  void encode_row(int v, const MaskRow& on, const VertexImage& p);
  std::uint32_t find(std::uint32_t i);
  void unite(std::uint32_t a, std::uint32_t b);
  void join_rows(int v, const VertexImage& vertices);
  std::uint32_t resolve_clusters();
  void cluster_stats(std::uint32_t c, const VertexImage& vertices);
  void join_stacked_parts();
  static constexpr std::uint32_t kNoCluster = 0xffffffffu;  ///< a run's label beyond max_clusters

  LabelConfig cfg_;
  float tol_mm_;
  float tol_raw_per_mm2_;
  std::vector<Run> runs_;  ///< the frame's runs: the first nruns_
  std::uint32_t nruns_ = 0;
  std::vector<MaskRow> bits_;             ///< label(mask bytes): the mask as row bitsets
  std::vector<std::uint32_t> row_start_;  ///< first run of each row, plus one past the end
  std::vector<std::uint32_t> parent_;     ///< union-find over runs
  std::vector<std::uint32_t> cluster_of_root_;
  std::vector<std::uint32_t> run_begin_;  ///< cluster c's runs: run_order_[run_begin_[c], run_begin_[c + 1])
  std::vector<std::uint32_t> fill_;       ///< (counting sort)
  std::vector<std::uint32_t> run_order_;  ///< run indices grouped by cluster, in run order within each
  std::vector<Cluster> clusters_;
  std::vector<std::uint32_t> cparent_;  ///< union-find over clusters for the stacking joins
  std::vector<std::uint32_t> remap_;
  std::vector<Cluster> merged_;
  std::uint32_t stacked_joins_ = 0;
  bool overflow_ = false;
};

}  // namespace kp
