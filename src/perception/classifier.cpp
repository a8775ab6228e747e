// Stage 5: height classes (paper 4.3), socket slice gathering, circle fit validity, enemy robot.
#include "kp/classifier.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <numbers>
#include <span>

#include "kp/field_filter.hpp"
#include "kp/simd.hpp"

namespace kp {

namespace {

// For each 8-bit mask, the indices of its set lanes in order, then zeros: a shuffle by it packs those lanes
// to the front. Made at compile time (no static initialiser: the AVX2 copy of this file must run no code
// before the CPU is known to have AVX2).
struct PackLanes {
  std::int32_t lanes[256][8] = {};
  constexpr PackLanes() {
    for (int m = 0; m < 256; ++m) {
      int k = 0;
      for (int lane = 0; lane < 8; ++lane)
        if ((m >> lane) & 1) lanes[m][k++] = lane;
    }
  }
};
constexpr PackLanes kPackLanes;

// The smallest and largest of float(-by x + bx y) over the points (lo and hi come in as the starting values):
// four points at a time, each value computed as one by one (the same floats).
void silhouette_extent(std::span<const Point2f> pts, double bx, double by, float& lo, float& hi) {
  using simd::D4;
  using simd::F4;
  const D4 zero = {};
  const D4 vbx = zero + bx, vnby = zero - by;
  F4 lo4 = F4{} + lo, hi4 = F4{} + hi;
  std::size_t i = 0;
  for (; i + 4 <= pts.size(); i += 4) {
    simd::V8 v;  // x0 y0 x1 y1 x2 y2 x3 y3
    simd::load(pts.data() + i, v);
    D4 x, y;
    simd::points_to_doubles(v, x, y);
    F4 l;
    simd::doubles_to_floats(vnby * x + vbx * y, l);
    lo4 = l < lo4 ? l : lo4;
    hi4 = l > hi4 ? l : hi4;
  }
  for (int k = 0; k < 4; ++k) {
    lo = std::min(lo, lo4[k]);
    hi = std::max(hi, hi4[k]);
  }
  for (; i < pts.size(); ++i) {
    const auto l = static_cast<float>(-by * pts[i].x + bx * pts[i].y);
    lo = std::min(lo, l);
    hi = std::max(hi, l);
  }
}

}  // namespace

std::string_view verdict_name(Verdict v) {
  switch (v) {
    case Verdict::kElement:
      return "element";
    case Verdict::kTooLow:
      return "too_low";
    case Verdict::kFewFitPoints:
      return "few_fit_points";
    case Verdict::kTooWide:
      return "too_wide";
    case Verdict::kFitFailed:
      return "fit_failed";
    case Verdict::kRadius:
      return "radius";
    case Verdict::kResidual:
      return "residual";
    case Verdict::kBetweenClasses:
      return "between_classes";
    case Verdict::kWideAbove:
      return "wide_above";
  }
  return "unknown";
}

std::optional<ElementClass> class_by_height(const ClassifyConfig& cfg, float max_h_mm) {
  const double h = max_h_mm;
  if (h < cfg.min_element_height_mm) return std::nullopt;
  if (h < cfg.pawn_max_mm) return ElementClass::kPawn;
  if (h < cfg.two_pawns_min_mm) return std::nullopt;  // between a pawn and two pawns: nothing of the game
  if (h < cfg.two_pawns_max_mm) return ElementClass::kTwoPawns;
  if (h < cfg.king_max_mm) return ElementClass::kKing;
  if (h < cfg.king_on_pawn_max_mm) return ElementClass::kKingOnPawn;
  return ElementClass::kKingOnTwoPawns;
}

Classifier::Classifier(const ClassifyConfig& cfg, double depth_scale_cm, int max_clusters)
    : cfg_(cfg),
      raw_step_per_mm2_(1.0 / (10.0 * depth_scale_cm)),
      sorted_(kPixels + 8),  // (the slice gathering stores eight points at a time)
      run_order_(kPixels),
      offset_(static_cast<std::size_t>(std::max(1, max_clusters)) + 1),
      cursor_(static_cast<std::size_t>(std::max(1, max_clusters))),
      slice_begin_(static_cast<std::size_t>(std::max(1, max_clusters)) + 1),
      fitted_(static_cast<std::size_t>(std::max(1, max_clusters))),
      thinned_(static_cast<std::size_t>(std::max(3, cfg.max_fit_points))) {
  verdicts_.reserve(static_cast<std::size_t>(std::max(1, max_clusters)));
}

// Socket-slice vertices of one run, packed as points from sorted_[ns]: eight heights at a time, the last
// eight masked to the run (the pixels past it exist: the next row or plane); most of a cluster is above the
// slice. Returns the new end.
std::size_t Classifier::gather_run(const Run& run, const VertexImage& vertices, std::size_t ns) {
  const int row = run.row * kWidth;
  const float* px = vertices.x_mm() + row;
  const float* py = vertices.y_mm() + row;
  const float* ph = vertices.h_mm() + row;
  const simd::V8 zero = {};
  const simd::V8 s_lo = zero + static_cast<float>(cfg_.slice_min_mm);
  const simd::V8 s_hi = zero + static_cast<float>(cfg_.slice_max_mm);
  for (int u = run.begin; u < run.end; u += 8) {
    simd::V8 h;
    simd::load(ph + u, h);
    std::uint32_t in = simd::bits_from_lanes((h >= s_lo) & (h <= s_hi));
    if (run.end - u < 8) in &= (1u << (run.end - u)) - 1u;
    if (!in) continue;
    // the slice lanes' x and y packed to the front, interleaved as points, stored as eight (the ones past
    // the slice are overwritten next)
    simd::V8 x, y;
    simd::load(px + u, x);
    simd::load(py + u, y);
    simd::I8 pick;
    simd::load(kPackLanes.lanes[in], pick);
    simd::V8 xs, ys, p0, p1;
    simd::permute(x, pick, xs);
    simd::permute(y, pick, ys);
    simd::interleave(xs, ys, p0, p1);
    simd::store(sorted_.data() + ns, p0);
    simd::store(sorted_.data() + ns + 4, p1);
    ns += static_cast<std::size_t>(simd::count_bits8(in));
  }
  return ns;
}

// Gathers the socket-slice vertices of the clusters worth fitting (big and high enough), grouped by
// cluster: their runs first sorted by cluster (counting sort, in run order within each), then each
// cluster's slice vertices read run by run. Cluster c's slice points are then
// sorted_[slice_begin_[c], slice_begin_[c + 1]).
void Classifier::gather_slices(std::span<const Run> runs, std::span<const Cluster> clusters,
                               const VertexImage& vertices, std::size_t nc) {
  const auto min_px = static_cast<std::uint32_t>(std::max(0, cfg_.min_pixels));
  for (std::size_t c = 0; c < nc; ++c)  // (a byte per cluster: the sort reads it twice per run)
    fitted_[c] = clusters[c].pixels >= min_px && clusters[c].max_h_mm >= cfg_.min_element_height_mm;
  const auto fits = [&](std::uint32_t label) { return label < nc && fitted_[label]; };
  group_runs_by_cluster(runs, nc, fits, offset_.data(), cursor_.data(), run_order_.data());
  std::size_t ns = 0;
  for (std::size_t c = 0; c < nc; ++c) {
    slice_begin_[c] = static_cast<std::uint32_t>(ns);
    for (std::uint32_t k = offset_[c]; k < offset_[c + 1]; ++k)
      ns = gather_run(runs[run_order_[k]], vertices, ns);
  }
  slice_begin_[nc] = static_cast<std::uint32_t>(ns);
}

// Cluster c's slice points, thinned evenly to max_fit_points (the fits' cost grows with the points, their
// accuracy hardly).
std::span<const Point2f> Classifier::fit_points(std::size_t c) {
  std::span<const Point2f> pts(sorted_.data() + slice_begin_[c], slice_begin_[c + 1] - slice_begin_[c]);
  if (pts.size() <= thinned_.size()) return pts;
  const double step = static_cast<double>(pts.size()) / static_cast<double>(thinned_.size());
  for (std::size_t k = 0; k < thinned_.size(); ++k) thinned_[k] = pts[static_cast<std::size_t>(k * step)];
  return {thinned_.data(), thinned_.size()};
}

// The circle fit of an element candidate of height class hc and its verdict (paper section 4.3); an element
// fills d's class, centre and fit.
void Classifier::fit_element(const Cluster& cl, ElementClass hc, std::span<const Point2f> pts,
                             ClusterVerdict& cv, Detection& d) const {
  // Start the known-radius fit one radius behind the visible arc (its centroid lies ~0.6 r in front).
  double mx = 0.0, my = 0.0;
  centroid(pts, mx, my);
  const double dist = std::max(1.0, std::hypot(mx, my));
  const CircleFit known = fit_circle_known_radius(pts, cfg_.radius_mm, mx + cfg_.radius_mm * 0.6 * mx / dist,
                                                  my + cfg_.radius_mm * 0.6 * my / dist);
  CircleFit chosen = known;
  double radius = 0.0;
  if (cfg_.fit_method == FitMethod::kAlgebraic) {
    chosen = fit_circle_algebraic(pts);  // the paper's normal equations, section 4.3
    radius = chosen.r;
  } else if (cfg_.fit_method == FitMethod::kGeometric) {
    chosen = fit_circle_geometric(pts, known);
    radius = chosen.r;
  } else {
    // Centre from the known radius; the radius check on the silhouette: the slice's extent across the line
    // of sight is 2 r, measured from pixel directions, which depth noise hardly moves (a fitted radius from
    // a front arc does not survive 2-3 cm of depth noise at 2.5 m).
    float lo = 1e9f, hi = -1e9f;
    silhouette_extent(pts, mx / dist, my / dist, lo, hi);
    radius = 0.5 * (hi - lo);
  }
  const double range = std::hypot(chosen.cx, chosen.cy);
  const double max_rms =
      std::max(cfg_.max_fit_rms_mm, cfg_.max_fit_rms_raw * range * range * raw_step_per_mm2_);
  cv.radius_mm = static_cast<float>(radius);
  cv.rms_mm = static_cast<float>(chosen.rms);
  cv.max_rms_mm = static_cast<float>(max_rms);
  const bool king =
      hc == ElementClass::kKing || hc == ElementClass::kKingOnPawn || hc == ElementClass::kKingOnTwoPawns;
  if (!chosen.ok) {
    cv.verdict = Verdict::kFitFailed;
  } else if (std::fabs(radius - cfg_.radius_mm) > cfg_.radius_tolerance_mm) {
    cv.verdict = Verdict::kRadius;
  } else if (chosen.rms > max_rms) {
    cv.verdict = Verdict::kResidual;
  } else if (king && cl.upper_width_mm() > cfg_.king_max_upper_width_mm) {
    cv.verdict = Verdict::kWideAbove;  // a round robot base, or a robot whose flat front fits a circle
  } else {
    cv.verdict = Verdict::kElement;
    d.cls = hc;
    d.robot_x_mm = static_cast<float>(chosen.cx);
    d.robot_y_mm = static_cast<float>(chosen.cy);
    d.radius_mm = static_cast<float>(radius);
    d.fit_rms_mm = static_cast<float>(chosen.rms);
    d.fit_points = cv.fit_points;
  }
}

// The element test of a cluster high enough for one: a height class, enough slice points, a footprint no
// wider than an element's (grown with range), then the circle fit.
void Classifier::judge(const Cluster& cl, std::optional<ElementClass> hc, std::span<const Point2f> pts,
                       ClusterVerdict& cv, Detection& d) const {
  const double range2 = static_cast<double>(cl.mean_x()) * cl.mean_x() + cl.mean_y() * cl.mean_y();
  const double limit = cfg_.max_element_extent_mm + cfg_.max_element_extent_raw * range2 * raw_step_per_mm2_;
  if (!hc) {
    cv.verdict = Verdict::kBetweenClasses;
  } else if (pts.size() < static_cast<std::size_t>(cfg_.min_fit_points)) {
    cv.verdict = Verdict::kFewFitPoints;
  } else if (cv.extent_x_mm > limit || cv.extent_y_mm > limit) {
    cv.verdict = Verdict::kTooWide;
  } else {
    fit_element(cl, *hc, pts, cv, d);
  }
}

// A cluster that is no element: the enemy robot if it is tall enough and, above a king's base stack, wide
// enough (a king whose base is hidden shows only its narrow figure); false if it is dropped.
bool Classifier::as_robot(const Cluster& cl, ClusterVerdict& cv, Detection& d) const {
  const bool narrow_and_tall =
      cl.max_h_mm >= cfg_.two_pawns_max_mm && cl.upper_extent_mm() < cfg_.robot_min_width_mm;
  if (cl.max_h_mm < cfg_.robot_min_height_mm || narrow_and_tall) return false;
  cv.robot = true;
  d.cls = ElementClass::kRobot;
  d.robot_x_mm = cl.mean_x();
  d.robot_y_mm = cl.mean_y();
  return true;
}

namespace {

// A cluster's verdict record, before the element test.
ClusterVerdict verdict_of(const Cluster& cl, std::size_t c) {
  ClusterVerdict cv;
  cv.cluster = static_cast<std::uint32_t>(c);
  cv.x_mm = cl.mean_x();
  cv.y_mm = cl.mean_y();
  cv.max_h_mm = cl.max_h_mm;
  cv.min_h_mm = cl.min_h_mm;
  cv.extent_x_mm = cl.max_x_mm - cl.min_x_mm;
  cv.extent_y_mm = cl.max_y_mm - cl.min_y_mm;
  cv.pixels = cl.pixels;
  return cv;
}

// What every detection carries beside its class and centre: height, size, nearest point, range, bearing,
// width across the line of sight and, with a pose, the field-frame centre.
void complete(const Cluster& cl, const std::optional<PoseTransform>& tf, Detection& d) {
  d.height_mm = cl.max_h_mm;
  d.pixels = cl.pixels;
  d.nearest_x_mm = cl.nearest_x_mm;
  d.nearest_y_mm = cl.nearest_y_mm;
  d.range_mm = std::hypot(d.robot_x_mm, d.robot_y_mm);
  const float bearing = std::atan2(d.robot_y_mm, d.robot_x_mm);
  d.bearing_deg = static_cast<float>(bearing * 180.0 / std::numbers::pi);
  const float ext_x = cl.max_x_mm - cl.min_x_mm, ext_y = cl.max_y_mm - cl.min_y_mm;
  d.width_mm = std::fabs(ext_x * std::sin(bearing)) + std::fabs(ext_y * std::cos(bearing));
  if (tf) {
    d.has_field = true;
    tf->to_field(d.robot_x_mm, d.robot_y_mm, d.field_x_mm, d.field_y_mm);
  }
}

}  // namespace

std::size_t Classifier::KP_AVX2_ENTRY(classify)(std::span<const Run> runs, std::span<const Cluster> clusters,
                                                const VertexImage& vertices,
                                                const std::optional<Pose2D>& pose, std::span<Detection> out,
                                                ClassifyStats& stats) {
  KP_DISPATCH(classify_avx2(runs, clusters, vertices, pose, out, stats));
  stats = {};
  verdicts_.clear();
  stats.clusters = static_cast<std::uint32_t>(clusters.size());
  const std::size_t nc = std::min(clusters.size(), offset_.size() - 1);
  const auto min_px = static_cast<std::uint32_t>(std::max(0, cfg_.min_pixels));
  gather_slices(runs, clusters, vertices, nc);
  std::optional<PoseTransform> tf;
  if (pose) tf.emplace(*pose);
  std::size_t n = 0;
  for (std::size_t c = 0; c < nc; ++c) {
    const Cluster& cl = clusters[c];
    if (cl.pixels < min_px) {
      ++stats.too_small;
      continue;
    }
    ClusterVerdict cv = verdict_of(cl, c);
    const std::optional<ElementClass> hc = class_by_height(cfg_, cl.max_h_mm);
    if (!hc && cl.max_h_mm < cfg_.min_element_height_mm) {
      ++stats.too_low;
      cv.verdict = Verdict::kTooLow;
      verdicts_.push_back(cv);
      continue;
    }
    const std::span<const Point2f> pts = fit_points(c);
    cv.fit_points = static_cast<std::uint32_t>(slice_begin_[c + 1] - slice_begin_[c]);
    Detection d;
    judge(cl, hc, pts, cv, d);
    const bool kept = cv.verdict == Verdict::kElement || as_robot(cl, cv, d);
    verdicts_.push_back(cv);
    if (!kept) {
      ++stats.rejected;
      continue;
    }
    complete(cl, tf, d);
    if (n < out.size()) {
      out[n++] = d;
    } else {
      ++stats.truncated;
    }
  }
  std::sort(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n),
            [](const Detection& a, const Detection& b) { return a.range_mm < b.range_mm; });
  return n;
}

}  // namespace kp
