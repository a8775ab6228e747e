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

constexpr std::size_t kMaxSplitRuns = 4096;    // a cluster with more runs in its socket slice is not split
constexpr std::uint32_t kRobotSamples = 4096;  // a robot's points sampled for its median and quartiles
// A robot's top: its points this close to its highest (the beacon support), whose visible face is this far
// in front of its middle (a 40 mm radius mast: pi/4 of it) (mm).
constexpr float kRobotTopBandMm = 60.0f;
constexpr double kRobotTopDepthMm = 31.0;
constexpr std::size_t kMaxParts = 4;  // parts of one cluster tested as elements, the largest first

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

// Counts the rows of a slice whose outer edges are cut, each edge sorted into left or right by its pixels'
// position across the line of sight to (bx, by) (the image may be mirrored); a side is cut on a quarter of
// the rows with slice points, two at least.
struct CutRows {
  const float* px;
  const float* py;
  double bx, by;
  int rows = 0, left = 0, right = 0;
  // One row with slice points: its first pixel b and last pixel e (image indices), and which are cut.
  void add(int b, int e, bool cut_b, bool cut_e) {
    ++rows;
    if (!cut_b && !cut_e) return;
    const bool b_left = -by * px[b] + bx * py[b] >= -by * px[e] + bx * py[e];
    left += (b_left ? cut_b : cut_e) ? 1 : 0;
    right += (b_left ? cut_e : cut_b) ? 1 : 0;
  }
  Cut cut() const {
    const auto side = [&](int n) { return n >= 2 && 4 * n >= rows; };
    return static_cast<Cut>((side(left) ? 1 : 0) | (side(right) ? 2 : 0));
  }
};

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
    case Verdict::kCutBothSides:
      return "cut_both_sides";
    case Verdict::kCentreHidden:
      return "centre_hidden";
    case Verdict::kStraightFaces:
      return "straight_faces";
    case Verdict::kTouchingTop:
      return "touching_top";
    case Verdict::kTouchingRadius:
      return "touching_radius";
  }
  return "unknown";
}

std::string_view cut_name(Cut c) {
  switch (c) {
    case Cut::kNone:
      return "none";
    case Cut::kLeft:
      return "left";
    case Cut::kRight:
      return "right";
    case Cut::kBoth:
      return "both";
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
      cut_(static_cast<std::size_t>(std::max(1, max_clusters))),
      det_verdict_(static_cast<std::size_t>(std::max(1, max_clusters))),
      thinned_(static_cast<std::size_t>(std::max(3, cfg.max_fit_points))),
      run_end_(kPixels),
      slice_runs_(kMaxSplitRuns),
      robot_points_(kRobotSamples),
      robot_sorted_(kRobotSamples) {
  verdicts_.reserve(static_cast<std::size_t>(std::max(1, max_clusters)));
}

// Slice vertices (heights in the band) of columns [begin, end) of one row, packed as points from
// sorted_[ns]: eight heights at a time, the last eight masked to the run (the pixels past it exist: the next
// row or plane); most of a cluster is above the slice. Returns the new end.
std::size_t Classifier::gather_run(const RowSpan& span, const VertexImage& vertices, std::size_t ns,
                                   Band band) {
  const int row = span.row, begin = span.begin, end = span.end;
  const float* px = vertices.x_mm() + row * kWidth;
  const float* py = vertices.y_mm() + row * kWidth;
  const float* ph = vertices.h_mm() + row * kWidth;
  const simd::V8 zero = {};
  const simd::V8 s_lo = zero + band.lo_mm;
  const simd::V8 s_hi = zero + band.hi_mm;
  for (int u = begin; u < end; u += 8) {
    simd::V8 h;
    simd::load(ph + u, h);
    std::uint32_t in = simd::bits_from_lanes((h >= s_lo) & (h <= s_hi));
    if (end - u < 8) in &= (1u << (end - u)) - 1u;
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

// Whether run r's edge on the side step (-1: its first pixel, +1: its last) borders a nearer object: the
// next run of the frame on that side and row (another cluster's: a cluster's first and last runs of a row
// are its outer ones) begins at most occluder_gap_px pixels away (the projector's shadow) and its nearest
// pixel is occluder_margin_mm nearer. Mask pixels only: the vertices elsewhere are not this frame's.
bool Classifier::cut_beside(std::span<const Run> runs, const VertexImage& vertices, std::uint32_t r,
                            int step) const {
  if (step < 0 ? r == 0 : r + 1 >= runs.size()) return false;
  const Run& run = runs[r];
  const Run& next = runs[step < 0 ? r - 1 : r + 1];
  if (next.row != run.row || next.label == run.label) return false;
  const int edge = step < 0 ? run.begin : run.end - 1;
  const int beside = step < 0 ? next.end - 1 : next.begin;
  if (std::abs(edge - beside) - 1 > cfg_.occluder_gap_px) return false;
  const float* depth = vertices.depth_mm() + run.row * kWidth;
  return depth[beside] < depth[edge] - static_cast<float>(cfg_.occluder_margin_mm);
}

// Cluster c's slice vertices from sorted_[ns], row by row (its runs come grouped by row, left to right).
// A row whose outer edge borders a nearer object loses its occluder_border_px pixels there (mixed depths);
// cut says which sides are cut on at least a quarter of the rows with slice vertices. Returns the new end.
std::size_t Classifier::gather_cluster(const FrameView& f, const Cluster& cl, std::size_t c, std::size_t ns,
                                       Band band, Cut& cut) {
  const std::span<const Run> runs = f.runs;
  const VertexImage& vertices = f.vertices;
  CutRows cuts{vertices.x_mm(), vertices.y_mm(), cl.mean_x(), cl.mean_y()};
  for (std::uint32_t k = offset_[c], last = k; k < offset_[c + 1]; k = last + 1) {
    const Run& first = runs[run_order_[k]];
    last = k;
    while (last + 1 < offset_[c + 1] && runs[run_order_[last + 1]].row == first.row) ++last;
    const int row0 = first.row * kWidth;
    const int b = first.begin, e = runs[run_order_[last]].end;
    const bool cut_b = cfg_.occlusion && cut_beside(runs, vertices, run_order_[k], -1);
    const bool cut_e = cfg_.occlusion && cut_beside(runs, vertices, run_order_[last], +1);
    const std::size_t before = ns;
    const int border = cfg_.occluder_border_px;
    for (std::uint32_t j = k; j <= last; ++j) {
      const Run& run = runs[run_order_[j]];
      const int rb = (j == k && cut_b) ? run.begin + border : run.begin;
      const int re = (j == last && cut_e) ? run.end - border : run.end;
      if (rb < re) ns = gather_run({run.row, rb, re}, vertices, ns, band);
      if (recording_) run_end_[j] = static_cast<std::uint32_t>(ns);
    }
    if (ns != before) cuts.add(row0 + b, row0 + e - 1, cut_b, cut_e);
  }
  cut = cuts.cut();
  return ns;
}

// Gathers the socket-slice vertices of the clusters worth fitting (big and high enough), grouped by
// cluster: their runs first sorted by cluster (counting sort, in run order within each), then each
// cluster's slice vertices read row by row. Cluster c's slice points are then
// sorted_[slice_begin_[c], slice_begin_[c + 1]).
void Classifier::gather_slices(std::span<const Run> runs, std::span<const Cluster> clusters,
                               const VertexImage& vertices, std::size_t nc) {
  const auto min_px = static_cast<std::uint32_t>(std::max(0, cfg_.min_pixels));
  // (a byte per cluster: the sort reads it twice per run; a cluster entirely above both slices has none)
  const double lowest = std::max(cfg_.slice_max_mm, cfg_.occlusion ? cfg_.upper_slice_max_mm : 0.0);
  for (std::size_t c = 0; c < nc; ++c)
    fitted_[c] = clusters[c].pixels >= min_px && clusters[c].max_h_mm >= cfg_.min_element_height_mm &&
                 clusters[c].min_h_mm <= lowest;
  const auto fits = [&](std::uint32_t label) { return label < nc && fitted_[label]; };
  group_runs_by_cluster(runs, nc, fits, offset_.data(), cursor_.data(), run_order_.data());
  const Band band{static_cast<float>(cfg_.slice_min_mm), static_cast<float>(cfg_.slice_max_mm)};
  std::size_t ns = 0;
  recording_ = true;  // (each run's slice end, for the split of a cluster that is no element)
  for (std::size_t c = 0; c < nc; ++c) {
    slice_begin_[c] = static_cast<std::uint32_t>(ns);
    cut_[c] = Cut::kNone;
    if (fitted_[c]) ns = gather_cluster({runs, vertices}, clusters[c], c, ns, band, cut_[c]);
  }
  recording_ = false;
  slice_begin_[nc] = static_cast<std::uint32_t>(ns);
  slices_end_ = ns;
}

// The slice points sorted_[begin, end), thinned evenly to max_fit_points (the fits' cost grows with the
// points, their accuracy hardly).
std::span<const Point2f> Classifier::fit_points(std::size_t begin, std::size_t end) {
  std::span<const Point2f> pts(sorted_.data() + begin, end - begin);
  if (pts.size() <= thinned_.size()) return pts;
  const double step = static_cast<double>(pts.size()) / static_cast<double>(thinned_.size());
  for (std::size_t k = 0; k < thinned_.size(); ++k) thinned_[k] = pts[static_cast<std::size_t>(k * step)];
  return {thinned_.data(), thinned_.size()};
}

// The circle fit of an element candidate of height class hc and its verdict (paper section 4.3); an element
// fills d's class, centre and fit.
void Classifier::fit_element(const Cluster& cl, ElementClass hc, std::span<const Point2f> pts,
                             ClusterVerdict& cv, Detection& d) {
  // Start the known-radius fit one radius behind the visible arc (its centroid lies ~0.6 r in front).
  double mx = 0.0, my = 0.0;
  centroid(pts, mx, my);
  const double dist = std::max(1.0, std::hypot(mx, my));
  const double ux = mx / dist, uy = my / dist;  // the line of sight
  const CircleFit known = fit_circle_known_radius(pts, cfg_.radius_mm, mx + cfg_.radius_mm * 0.6 * mx / dist,
                                                  my + cfg_.radius_mm * 0.6 * my / dist);
  CircleFit chosen = known;
  double radius = 0.0;
  bool centre_hidden = false;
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
    // A side hidden by a nearer object leaves the other edge, one radius from the centre.
    float lo = 1e9f, hi = -1e9f;
    silhouette_extent(pts, ux, uy, lo, hi);
    const double centre = -uy * known.cx + ux * known.cy;  // across the line of sight, left positive
    radius = 0.5 * (hi - lo);
    if (cv.cut == Cut::kLeft) radius = centre - lo;
    if (cv.cut == Cut::kRight) radius = hi - centre;
    // A cut silhouette that stops short of the centre by more than a figure's half width may hide a
    // figure standing there.
    const double w = cfg_.figure_min_half_width_mm;
    centre_hidden = (cv.cut == Cut::kLeft && hi < centre - w) || (cv.cut == Cut::kRight && lo > centre + w);
    // Hidden on both sides: an arc wide enough to show its curvature, which the fit's residual checks.
    if (cv.cut == Cut::kBoth && hi - lo >= cfg_.both_cut_min_width_mm) radius = cfg_.radius_mm;
    if (cv.cut != Cut::kNone && hi - lo > 2.0 * (cfg_.radius_mm + cfg_.radius_tolerance_mm)) radius = hi - lo;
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
    cv.verdict = cv.cut == Cut::kBoth ? Verdict::kCutBothSides : Verdict::kRadius;
  } else if (chosen.rms > max_rms) {
    cv.verdict = Verdict::kResidual;
  } else if (centre_hidden) {
    cv.verdict = Verdict::kCentreHidden;
  } else if (straight_faces(pts, ux, uy, chosen.rms, cv)) {
    cv.verdict = Verdict::kStraightFaces;
  } else if (king &&
             (cl.upper_width_mm() > cfg_.king_max_upper_width_mm || !figure_inside(cl, pts, cv.cut))) {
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

// Whether, on a cut cluster, what rises above 150 mm stays clear of the slice's visible edges by
// figure_inset_mm (a king's figure is narrower than its base; a robot's body reaches its edge). Bearings
// as tangents y / x of the points ahead, which grow to the left.
bool Classifier::figure_inside(const Cluster& cl, std::span<const Point2f> pts, Cut cut) const {
  if (cut == Cut::kNone || cl.up_max_t < cl.up_min_t) return true;
  float lo = 1e9f, hi = -1e9f;
  for (const Point2f& p : pts) {
    if (p.x <= 1.0f) continue;
    lo = std::min(lo, p.y / p.x);
    hi = std::max(hi, p.y / p.x);
  }
  if (hi < lo) return true;
  const float range = std::hypot(cl.mean_x(), cl.mean_y());
  const float t = 0.5f * (lo + hi);
  const auto inset = static_cast<float>(cfg_.figure_inset_mm / std::max(1.0f, range) * (1.0 + t * t));
  const bool right_clear = cl.up_min_t >= lo + inset, left_clear = cl.up_max_t <= hi - inset;
  if (cut == Cut::kBoth) return right_clear && left_clear;
  return cut == Cut::kLeft ? right_clear : left_clear;
}

// Whether one or two straight faces (a box's) fit the slice nearly as well as the circle (rms, mm) or
// better; writes their residual into cv. (u: the direction of the line of sight.)
bool Classifier::straight_faces(std::span<const Point2f> pts, double ux, double uy, double rms,
                                ClusterVerdict& cv) const {
  cv.faces_rms_mm = static_cast<float>(two_faces_rms(pts, ux, uy));
  const double ratio = cv.cut == Cut::kNone ? cfg_.min_faces_ratio : cfg_.min_faces_ratio_cut;
  return cv.faces_rms_mm < ratio * rms;
}

// The element test of a cluster high enough for one: a height class, enough slice points, a footprint no
// wider than an element's (grown with range), then the circle fit.
void Classifier::judge(const Cluster& cl, std::optional<ElementClass> hc, std::span<const Point2f> pts,
                       ClusterVerdict& cv, Detection& d) {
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

// A stack (two pawns, a king on pawns) whose socket slice is cut or hidden: the same test on a second slice
// higher in its lower 100 mm cylinder, gathered past every cluster's socket slice.
void Classifier::judge_upper_slice(const FrameView& f, const Cluster& cl, ElementClass hc, std::size_t c,
                                   ClusterVerdict& cv, Detection& d) {
  const bool stack =
      hc == ElementClass::kTwoPawns || hc == ElementClass::kKingOnPawn || hc == ElementClass::kKingOnTwoPawns;
  // (only where the socket slice failed: the footprint and height tests would fail the same way)
  const Verdict v = cv.verdict;
  const bool slice_failed = v == Verdict::kFewFitPoints ||
                            (cv.cut != Cut::kNone &&
                             (v == Verdict::kRadius || v == Verdict::kResidual || v == Verdict::kFitFailed ||
                              v == Verdict::kCutBothSides || v == Verdict::kCentreHidden));
  // (nor on what is wider above 150 mm than any figure: a robot)
  if (!cfg_.occlusion || !stack || !slice_failed || !fitted_[c] ||
      cl.upper_width_mm() > cfg_.king_max_upper_width_mm)
    return;
  ClusterVerdict up = cv;
  const Band band{static_cast<float>(cfg_.upper_slice_min_mm), static_cast<float>(cfg_.upper_slice_max_mm)};
  const std::size_t end = gather_cluster(f, cl, c, slices_end_, band, up.cut);
  up.fit_points = static_cast<std::uint32_t>(end - slices_end_);
  Detection ud;
  judge(cl, hc, fit_points(slices_end_, end), up, ud);
  if (up.verdict != Verdict::kElement) return;
  up.upper_slice = true;
  cv = up;
  d = ud;
}

// An element whose upper part a nearer object split off as a cluster of its own (a king's figure above a
// lower occluder): a dropped cluster standing over the element's footprint, from its top up, gives the
// element its height and so its class. (Nothing of the game floats, so it is the element's.) Not an element
// split off a cluster's slice: that cluster, what it touches, stands over it by construction, and its top
// was measured on its own.
void Classifier::raise_split_tops(std::span<Detection> dets) {
  if (!cfg_.occlusion) return;
  for (std::size_t i = 0; i < dets.size(); ++i) {
    Detection& d = dets[i];
    if (d.cls == ElementClass::kRobot || verdicts_[det_verdict_[i]].touching) continue;
    float top = d.height_mm;
    for (const ClusterVerdict& v : verdicts_) {
      if (v.verdict == Verdict::kElement || v.robot || v.max_h_mm <= top) continue;
      const bool above = v.min_h_mm >= d.height_mm - static_cast<float>(cfg_.split_top_overlap_mm);
      if (above && std::hypot(v.x_mm - d.robot_x_mm, v.y_mm - d.robot_y_mm) <= cfg_.radius_mm)
        top = v.max_h_mm;
    }
    if (top == d.height_mm) continue;
    if (const auto hc = class_by_height(cfg_, top)) {
      d.cls = *hc;
      d.height_mm = top;
      verdicts_[det_verdict_[i]].split_top = true;
    }
  }
}

// Elements whose centres lie within one radius are one element a nearer object splits in two (two
// elements' centres are at least two radii apart): the one with more slice points stays, with the higher
// class. Returns the detections left.
std::size_t Classifier::merge_split_elements(std::span<Detection> dets) const {
  std::size_t n = dets.size();
  if (!cfg_.occlusion) return n;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      Detection &a = dets[i], &b = dets[j];
      if (a.cls == ElementClass::kRobot || b.cls == ElementClass::kRobot) continue;
      if (std::hypot(a.robot_x_mm - b.robot_x_mm, a.robot_y_mm - b.robot_y_mm) > cfg_.radius_mm) continue;
      if (b.fit_points > a.fit_points) std::swap(a, b);
      a.cls = std::max(a.cls, b.cls);
      a.height_mm = std::max(a.height_mm, b.height_mm);
      a.pixels += b.pixels;
      dets[j] = dets[--n];
      --j;
    }
  }
  return n;
}

// A cluster that is no element: the enemy robot if it is tall enough and, above a king's base stack, wide
// enough (a king whose base is hidden shows only its narrow figure), but not taller than a robot (a person
// beside a station's field); false if it is dropped.
bool Classifier::as_robot(const Cluster& cl, ClusterVerdict& cv, Detection& d) const {
  const bool narrow_and_tall =
      cl.max_h_mm >= cfg_.two_pawns_max_mm && cl.upper_extent_mm() < cfg_.robot_min_width_mm;
  if (cl.max_h_mm < cfg_.robot_min_height_mm || narrow_and_tall) return false;
  if (cl.max_h_mm > cfg_.robot_max_height_mm) {
    cv.person = true;
    return false;
  }
  cv.robot = true;
  d.cls = ElementClass::kRobot;
  d.robot_x_mm = cl.mean_x();
  d.robot_y_mm = cl.mean_y();
  return true;
}

// A robot's centre in the top view three more ways: the median of x and of y and the mean of the points
// inside both inter-quartile ranges, from an even sample of its points, and the middle of its top (the
// beacon support every robot carries: it turns with the robot without moving). The tracker compares them
// with the centroid and the nearest point (tracking.md). Unless asked for (set_robot_centres), or without
// its runs (a cluster not fitted), all are the centroid.
void Classifier::robot_centres(const FrameView& f, std::size_t c, const Cluster& cl, Detection& d) {
  d.median_x_mm = d.trimmed_x_mm = d.top_x_mm = cl.mean_x();
  d.median_y_mm = d.trimmed_y_mm = d.top_y_mm = cl.mean_y();
  if (!robot_centres_ || !fitted_[c]) return;
  const std::uint32_t step = cl.pixels / kRobotSamples + 1;
  const float* px = f.vertices.x_mm();
  const float* py = f.vertices.y_mm();
  const float* ph = f.vertices.h_mm();
  const float top = cl.max_h_mm - kRobotTopBandMm;
  std::size_t n = 0;
  std::uint32_t skip = 0, top_n = 0;
  double top_x = 0.0, top_y = 0.0;
  for (std::uint32_t k = offset_[c]; k < offset_[c + 1]; ++k) {
    const Run& run = f.runs[run_order_[k]];
    for (int i = run.row * kWidth + run.begin; i < run.row * kWidth + run.end; ++i) {
      if (ph[i] >= top) {
        top_x += px[i];
        top_y += py[i];
        ++top_n;
      }
      if (++skip < step || n == kRobotSamples) continue;
      skip = 0;
      robot_points_[n++] = {px[i], py[i]};
    }
  }
  if (top_n > 0) {  // the top's visible face, pushed back to its middle
    const double tx = top_x / top_n, ty = top_y / top_n, r = std::max(1.0, std::hypot(tx, ty));
    d.top_x_mm = static_cast<float>(tx + kRobotTopDepthMm * tx / r);
    d.top_y_mm = static_cast<float>(ty + kRobotTopDepthMm * ty / r);
  }
  if (n < 4) return;
  // the quartiles of one coordinate: lower, median, upper
  const auto quartiles = [&](float Point2f::*axis) {
    float* v = robot_sorted_.data();
    for (std::size_t i = 0; i < n; ++i) v[i] = robot_points_[i].*axis;
    std::nth_element(v, v + n / 2, v + n);
    std::nth_element(v, v + n / 4, v + n / 2);
    std::nth_element(v + n / 2, v + 3 * n / 4, v + n);
    return std::array<float, 3>{v[n / 4], v[n / 2], v[3 * n / 4]};
  };
  const std::array<float, 3> qx = quartiles(&Point2f::x), qy = quartiles(&Point2f::y);
  d.median_x_mm = qx[1];
  d.median_y_mm = qy[1];
  double sx = 0.0, sy = 0.0;
  std::size_t inside = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Point2f& p = robot_points_[i];
    if (p.x < qx[0] || p.x > qx[2] || p.y < qy[0] || p.y > qy[2]) continue;
    sx += p.x;
    sy += p.y;
    ++inside;
  }
  if (inside == 0) return;
  d.trimmed_x_mm = static_cast<float>(sx / static_cast<double>(inside));
  d.trimmed_y_mm = static_cast<float>(sy / static_cast<double>(inside));
}

// The runs of cluster c with socket-slice points and where gather_slices put them; returns how many, 0 if
// there are more than kMaxSplitRuns.
std::size_t Classifier::split_slice_runs(std::size_t c) {
  std::size_t count = 0;
  std::uint32_t begin = slice_begin_[c];
  for (std::uint32_t k = offset_[c]; k < offset_[c + 1]; begin = run_end_[k++]) {
    if (run_end_[k] == begin) continue;
    if (count == slice_runs_.size()) return 0;
    const auto i = static_cast<std::uint32_t>(count++);
    slice_runs_[i] = {run_order_[k], begin, run_end_[k], i, run_end_[k] - begin};
  }
  return count;
}

// The part slice run i belongs to (its smallest run index), halving the path on the way.
std::uint32_t Classifier::root_of(std::uint32_t i) {
  while (slice_runs_[i].parent != i) {
    slice_runs_[i].parent = slice_runs_[slice_runs_[i].parent].parent;
    i = slice_runs_[i].parent;
  }
  return i;
}

// Joins the slice runs of adjacent rows that overlap in columns and whose depths in the middle of the
// overlap differ by at most the join tolerance: the parts of the slice as the labelling would find them
// without what lies above the slice (a pawn touching a box is joined to it at its top only).
void Classifier::join_slice_parts(const FrameView& f, std::size_t count) {
  const float* depth = f.vertices.depth_mm();
  for (std::size_t a0 = 0, a1 = 0; a0 < count; a0 = a1) {
    const int row = f.runs[slice_runs_[a0].run].row;
    a1 = a0;
    while (a1 < count && f.runs[slice_runs_[a1].run].row == row) ++a1;
    std::size_t b1 = a1;
    while (b1 < count && f.runs[slice_runs_[b1].run].row == row + 1) ++b1;
    for (std::size_t i = a0; i < a1; ++i) {
      for (std::size_t j = a1; j < b1; ++j) {
        const Run& p = f.runs[slice_runs_[i].run];
        const Run& q = f.runs[slice_runs_[j].run];
        const int lo = std::max(p.begin, q.begin), hi = std::min(p.end, q.end);
        if (lo >= hi) continue;
        const int mid = (lo + hi - 1) / 2;
        const double dp = depth[p.row * kWidth + mid], dq = depth[q.row * kWidth + mid];
        const double tol =
            std::max(cfg_.touching_join_mm, cfg_.touching_join_raw * dp * dp * raw_step_per_mm2_);
        if (std::fabs(dp - dq) > tol) continue;
        const std::uint32_t ri = root_of(static_cast<std::uint32_t>(i));
        const std::uint32_t rj = root_of(static_cast<std::uint32_t>(j));
        slice_runs_[std::max(ri, rj)].parent = std::min(ri, rj);
      }
    }
  }
}

// Which sides of a part of a split slice border a nearer object (as gather_cluster counts them): the outer
// runs of each of its rows, on a quarter of its rows at least. (Its edges beside the rest of its own cluster
// are not cut: that lies behind.)
Cut Classifier::part_cut(const FrameView& f, std::size_t count, std::uint32_t root, double bx, double by) {
  CutRows cuts{f.vertices.x_mm(), f.vertices.y_mm(), bx, by};
  for (std::size_t a = root; a < count;) {
    const int row = f.runs[slice_runs_[a].run].row;
    std::size_t first = count, last = count;
    for (; a < count && f.runs[slice_runs_[a].run].row == row; ++a) {
      if (root_of(static_cast<std::uint32_t>(a)) != root) continue;
      if (first == count) first = a;
      last = a;
    }
    if (first == count) continue;
    const std::uint32_t rb = slice_runs_[first].run, re = slice_runs_[last].run;
    cuts.add(row * kWidth + f.runs[rb].begin, row * kWidth + f.runs[re].end - 1,
             cut_beside(f.runs, f.vertices, rb, -1), cut_beside(f.runs, f.vertices, re, +1));
  }
  return cuts.cut();
}

// A split-off element's top: the highest point of cluster c within its radius less the inset around the
// detection's centre, on the near half (what it touches stands behind it), and the share of the points there
// within 10 mm of it (a pawn's top is a flat disc); also its pixels there and the nearest of them.
Classifier::PartTop Classifier::part_top(const FrameView& f, std::size_t c, Detection& d) const {
  const auto r = static_cast<float>(cfg_.radius_mm - cfg_.touching_top_inset_mm);
  const float r2 = r * r, cx = d.robot_x_mm, cy = d.robot_y_mm;
  const float range = std::max(1.0f, std::hypot(cx, cy)), ux = cx / range, uy = cy / range;
  const float* px = f.vertices.x_mm();
  const float* py = f.vertices.y_mm();
  const float* ph = f.vertices.h_mm();
  float top = 0.0f, nearest = 1e18f;
  std::uint32_t pixels = 0;
  const auto inside = [&](int i) {
    const float dx = px[i] - cx, dy = py[i] - cy;
    return dx * dx + dy * dy <= r2 && dx * ux + dy * uy <= 0.0f;
  };
  for (std::uint32_t k = offset_[c]; k < offset_[c + 1]; ++k) {
    const Run& run = f.runs[run_order_[k]];
    for (int i = run.row * kWidth + run.begin; i < run.row * kWidth + run.end; ++i) {
      if (!inside(i)) continue;
      ++pixels;
      top = std::max(top, ph[i]);
      const float d2 = px[i] * px[i] + py[i] * py[i];
      if (d2 < nearest) {
        nearest = d2;
        d.nearest_x_mm = px[i];
        d.nearest_y_mm = py[i];
      }
    }
  }
  std::uint32_t flat = 0;
  for (std::uint32_t k = offset_[c]; k < offset_[c + 1]; ++k) {
    const Run& run = f.runs[run_order_[k]];
    for (int i = run.row * kWidth + run.begin; i < run.row * kWidth + run.end; ++i)
      flat += inside(i) && ph[i] >= top - 10.0f ? 1 : 0;
  }
  d.pixels = pixels;
  return {top, pixels ? static_cast<float>(flat) / static_cast<float>(pixels) : 0.0f};
}

// Cluster c, no element itself, split along its socket slice: each part big enough (the largest kMaxParts)
// is tested as a pawn on its own points (judge_part), and one that passes becomes a detection of its own.
void Classifier::split_touching(const FrameView& f, std::size_t c, std::span<Detection> out, std::size_t& n) {
  const std::size_t count = split_slice_runs(c);
  if (count < 2) return;
  join_slice_parts(f, count);
  std::size_t roots = 0;
  for (std::size_t i = 0; i < count; ++i) {
    const std::uint32_t r = root_of(static_cast<std::uint32_t>(i));
    if (r == i)
      ++roots;
    else
      slice_runs_[r].points += slice_runs_[i].points;
  }
  if (roots < 2) return;
  const std::size_t gathered = slices_end_;
  for (std::size_t part = 0; part < kMaxParts; ++part) {
    std::uint32_t best = 0, best_points = 0;  // the largest part not tried yet
    for (std::size_t i = 0; i < count; ++i)
      if (slice_runs_[i].parent == i && slice_runs_[i].points > best_points) {
        best = static_cast<std::uint32_t>(i);
        best_points = slice_runs_[i].points;
      }
    if (best_points < static_cast<std::uint32_t>(cfg_.min_fit_points) ||
        gathered + best_points > sorted_.size())
      return;
    slice_runs_[best].points = 0;  // (tried)
    std::size_t ns = gathered;
    for (std::size_t i = best; i < count; ++i) {
      if (root_of(static_cast<std::uint32_t>(i)) != best) continue;
      for (std::uint32_t k = slice_runs_[i].begin; k < slice_runs_[i].end; ++k) sorted_[ns++] = sorted_[k];
    }
    PartOf po{c, Cut::kNone, gathered, ns};
    const Cluster pc = points_cluster(po);
    if (cfg_.occlusion) po.cut = part_cut(f, count, best, pc.mean_x(), pc.mean_y());
    judge_part(f, po, pc, out, n);
  }
}

// Points sorted_[begin, end) of a part as a cluster of their own: a pawn's slice, nothing above 150 mm.
Cluster Classifier::points_cluster(const PartOf& part) const {
  Cluster pc;
  for (std::size_t k = part.begin; k < part.end; ++k) {
    const Point2f p = sorted_[k];
    pc.sum_x_mm += p.x;
    pc.sum_y_mm += p.y;
    pc.min_x_mm = std::min(pc.min_x_mm, p.x);
    pc.max_x_mm = std::max(pc.max_x_mm, p.x);
    pc.min_y_mm = std::min(pc.min_y_mm, p.y);
    pc.max_y_mm = std::max(pc.max_y_mm, p.y);
  }
  pc.pixels = static_cast<std::uint32_t>(part.end - part.begin);
  pc.min_h_mm = static_cast<float>(cfg_.slice_min_mm);
  pc.max_h_mm = static_cast<float>(cfg_.slice_max_mm);
  return pc;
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

bool splittable(Verdict v) {  // the slice is not one element's: it may hold one beside something else
  return v == Verdict::kTooWide || v == Verdict::kBetweenClasses || v == Verdict::kRadius ||
         v == Verdict::kResidual || v == Verdict::kFitFailed || v == Verdict::kStraightFaces;
}

}  // namespace

// One part of a split cluster's slice (pc: its points as a cluster) tested as a pawn on its own points; it is
// recorded after the cluster's own verdict whether it passes or not.
void Classifier::judge_part(const FrameView& f, const PartOf& part, const Cluster& pc,
                            std::span<Detection> out, std::size_t& n) {
  ClusterVerdict cv = verdict_of(pc, part.cluster);
  cv.fit_points = pc.pixels;
  cv.cut = part.cut;
  cv.touching = true;
  Detection d;
  const std::span<const Point2f> pts = fit_points(part.begin, part.end);
  const double dist = std::max(1.0f, std::hypot(pc.mean_x(), pc.mean_y()));
  float lo = 1e9f, hi = -1e9f;  // (narrower than the visible edge to the centre of a cut pawn: no fit)
  silhouette_extent(pts, pc.mean_x() / dist, pc.mean_y() / dist, lo, hi);
  if (hi - lo < cfg_.radius_mm - cfg_.radius_tolerance_mm) {
    cv.verdict = Verdict::kRadius;
    cv.radius_mm = 0.5f * (hi - lo);
  } else {
    judge(pc, ElementClass::kPawn, pts, cv, d);
  }
  if (cv.verdict == Verdict::kElement) {
    accept_part(f, part.cluster, cv, d, out, n);
  } else if (verdicts_.size() < verdicts_.capacity()) {
    verdicts_.push_back(cv);
  }
}

// A part that passed the element test becomes a detection if its top inside its radius is a flat disc at a
// pawn's or two pawns' height (a king's figure there would be the other object's as likely as its own) and
// its radius is within the tighter tolerance; otherwise it is recorded with the verdict `touching_top` or
// `touching_radius`.
void Classifier::accept_part(const FrameView& f, std::size_t c, ClusterVerdict& cv, Detection& d,
                             std::span<Detection> out, std::size_t& n) {
  const PartTop pt = part_top(f, c, d);
  const float top = pt.top_mm;
  d.range_mm = std::hypot(d.robot_x_mm, d.robot_y_mm);
  const std::optional<ElementClass> hc = class_by_height(cfg_, top);
  const double tol = cfg_.touching_height_tolerance_mm;
  const bool pawn_high = std::fabs(top - 50.0) <= tol || std::fabs(top - 100.0) <= tol;
  const double radius_tol =
      cfg_.touching_radius_tolerance_mm + cfg_.touching_radius_tolerance_mm_per_m * d.range_mm / 1000.0;
  cv.max_h_mm = top;
  if (!hc || (*hc != ElementClass::kPawn && *hc != ElementClass::kTwoPawns) || !pawn_high ||
      pt.flat_share < cfg_.touching_min_top_share)
    cv.verdict = Verdict::kTouchingTop;
  else if (std::fabs(d.radius_mm - cfg_.radius_mm) > radius_tol)
    cv.verdict = Verdict::kTouchingRadius;
  if (verdicts_.size() == verdicts_.capacity()) return;
  if (cv.verdict != Verdict::kElement || n >= out.size()) {
    verdicts_.push_back(cv);
    return;
  }
  d.cls = *hc;
  d.height_mm = top;
  d.bearing_deg = static_cast<float>(std::atan2(d.robot_y_mm, d.robot_x_mm) * 180.0 / std::numbers::pi);
  d.width_mm = 2.0f * d.radius_mm;
  cv.x_mm = d.robot_x_mm;
  cv.y_mm = d.robot_y_mm;
  verdicts_.push_back(cv);
  det_verdict_[n] = static_cast<std::uint32_t>(verdicts_.size() - 1);
  out[n++] = d;
}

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
    cv.fit_points = static_cast<std::uint32_t>(slice_begin_[c + 1] - slice_begin_[c]);
    cv.cut = cut_[c];
    Detection d;
    judge(cl, hc, fit_points(slice_begin_[c], slice_begin_[c + 1]), cv, d);
    if (hc) judge_upper_slice({runs, vertices}, cl, *hc, c, cv, d);
    // (a round cluster whose centre is hidden is an element of unknown class, not the robot)
    const bool kept =
        cv.verdict == Verdict::kElement || (cv.verdict != Verdict::kCentreHidden && as_robot(cl, cv, d));
    verdicts_.push_back(cv);
    if (!kept) {
      ++stats.rejected;
      stats.people += cv.person ? 1 : 0;
    } else if (n < out.size()) {
      complete(cl, tf, d);
      if (d.cls == ElementClass::kRobot) robot_centres({runs, vertices}, c, cl, d);
      det_verdict_[n] = static_cast<std::uint32_t>(verdicts_.size() - 1);
      out[n++] = d;
    } else {
      ++stats.truncated;
    }
    if (cfg_.touching && fitted_[c] && splittable(cv.verdict)) {
      const std::size_t from = n;
      split_touching({runs, vertices}, c, out, n);
      for (std::size_t i = from; i < n; ++i)
        if (tf) {
          out[i].has_field = true;
          tf->to_field(out[i].robot_x_mm, out[i].robot_y_mm, out[i].field_x_mm, out[i].field_y_mm);
        }
    }
  }
  raise_split_tops(out.first(n));
  n = merge_split_elements(out.first(n));
  std::sort(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(n),
            [](const Detection& a, const Detection& b) { return a.range_mm < b.range_mm; });
  return n;
}

}  // namespace kp
