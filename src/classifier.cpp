// Stage 5: height classes (paper 4.3), socket slice gathering, circle fit validity, enemy robot.
#include "kp/classifier.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace kp {

std::optional<ElementClass> class_by_height(const ClassifyConfig& cfg, float max_h_mm) {
  const double h = max_h_mm;
  if (h < cfg.min_element_height_mm) return std::nullopt;
  if (h < cfg.pawn_max_mm) return ElementClass::kPawn;
  if (h < cfg.two_pawns_max_mm) return ElementClass::kTwoPawns;
  if (h < cfg.king_max_mm) return ElementClass::kKing;
  if (h < cfg.king_on_pawn_max_mm) return ElementClass::kKingOnPawn;
  return ElementClass::kKingOnTwoPawns;
}

Classifier::Classifier(const ClassifyConfig& cfg, double depth_scale_cm, int max_clusters)
    : cfg_(cfg),
      raw_step_per_mm2_(1.0 / (10.0 * depth_scale_cm)),
      slice_(kPixels),
      slice_cluster_(kPixels),
      sorted_(kPixels),
      offset_(static_cast<std::size_t>(std::max(1, max_clusters)) + 2) {}

std::size_t Classifier::classify(std::span<const Run> runs, std::span<const Cluster> clusters,
                                 const Vertex* vertices, const std::optional<Pose2D>& pose,
                                 std::span<Detection> out, ClassifyStats& stats) {
  stats = {};
  stats.clusters = static_cast<std::uint32_t>(clusters.size());
  const std::size_t nc = std::min(clusters.size(), offset_.size() - 2);
  const auto min_px = static_cast<std::uint32_t>(std::max(0, cfg_.min_pixels));

  // Gather the socket-slice vertices of the clusters worth fitting, grouped by cluster (counting sort).
  std::fill(offset_.begin(), offset_.begin() + static_cast<std::ptrdiff_t>(nc + 2), 0u);
  std::size_t ns = 0;
  const float s_lo = static_cast<float>(cfg_.slice_min_mm), s_hi = static_cast<float>(cfg_.slice_max_mm);
  for (const Run& run : runs) {
    if (run.label >= nc || clusters[run.label].pixels < min_px) continue;
    const Vertex* p = vertices + run.row * kWidth;
    for (int u = run.begin; u < run.end; ++u) {
      if (p[u].h_mm >= s_lo && p[u].h_mm <= s_hi) {
        slice_[ns] = {p[u].x_mm, p[u].y_mm};
        slice_cluster_[ns] = run.label;
        ++offset_[run.label + 2];
        ++ns;
      }
    }
  }
  for (std::size_t c = 2; c < nc + 2; ++c) offset_[c] += offset_[c - 1];
  for (std::size_t i = 0; i < ns; ++i) sorted_[offset_[slice_cluster_[i] + 1]++] = slice_[i];
  // now cluster c's slice points are sorted_[offset_[c], offset_[c + 1])

  const float cos_h = pose ? std::cos(pose->heading_rad) : 1.0f;
  const float sin_h = pose ? std::sin(pose->heading_rad) : 0.0f;
  std::size_t n = 0;
  for (std::size_t c = 0; c < nc; ++c) {
    const Cluster& cl = clusters[c];
    if (cl.pixels < min_px) {
      ++stats.too_small;
      continue;
    }
    const std::optional<ElementClass> hc = class_by_height(cfg_, cl.max_h_mm);
    if (!hc) {
      ++stats.too_low;
      continue;
    }
    const std::span<const Point2f> pts(sorted_.data() + offset_[c], offset_[c + 1] - offset_[c]);
    Detection d;
    bool element = false;
    const float ext_x = cl.max_x_mm - cl.min_x_mm, ext_y = cl.max_y_mm - cl.min_y_mm;
    if (pts.size() >= static_cast<std::size_t>(cfg_.min_fit_points) && ext_x <= cfg_.max_element_extent_mm &&
        ext_y <= cfg_.max_element_extent_mm) {
      // Initial circle: the paper's algebraic fit, else the slice centroid pushed back by one radius.
      const CircleFit alg = fit_circle_algebraic(pts);
      double mx = 0.0, my = 0.0;
      for (const Point2f& p : pts) {
        mx += p.x;
        my += p.y;
      }
      mx /= static_cast<double>(pts.size());
      my /= static_cast<double>(pts.size());
      const double dist = std::max(1.0, std::hypot(mx, my));
      CircleFit init;
      init.ok = true;
      init.cx = mx + cfg_.radius_mm * 0.6 * mx / dist;  // the visible arc's centroid lies ~0.6 r in front
      init.cy = my + cfg_.radius_mm * 0.6 * my / dist;
      init.r = cfg_.radius_mm;
      const CircleFit known = fit_circle_known_radius(pts, cfg_.radius_mm, init.cx, init.cy);
      CircleFit geo_init = known;
      const CircleFit geo = fit_circle_geometric(pts, geo_init);
      const CircleFit& chosen =
          cfg_.fit_method == FitMethod::kAlgebraic ? alg : (cfg_.fit_method == FitMethod::kGeometric ? geo : known);
      const double radius =
          cfg_.fit_method == FitMethod::kAlgebraic ? alg.r : (geo.ok ? geo.r : 0.0);
      const double range = std::hypot(chosen.cx, chosen.cy);
      const double max_rms =
          std::max(cfg_.max_fit_rms_mm, cfg_.max_fit_rms_raw * range * range * raw_step_per_mm2_);
      if (chosen.ok && std::fabs(radius - cfg_.radius_mm) <= cfg_.radius_tolerance_mm && chosen.rms <= max_rms) {
        element = true;
        d.cls = *hc;
        d.robot_x_mm = static_cast<float>(chosen.cx);
        d.robot_y_mm = static_cast<float>(chosen.cy);
        d.radius_mm = static_cast<float>(radius);
        d.fit_rms_mm = static_cast<float>(chosen.rms);
        d.fit_points = static_cast<std::uint32_t>(pts.size());
      }
    }
    if (!element) {
      if (cl.max_h_mm < cfg_.robot_min_height_mm) {
        ++stats.rejected;
        continue;
      }
      d.cls = ElementClass::kRobot;
      d.robot_x_mm = cl.mean_x();
      d.robot_y_mm = cl.mean_y();
    }
    d.height_mm = cl.max_h_mm;
    d.pixels = cl.pixels;
    d.nearest_x_mm = cl.nearest_x_mm;
    d.nearest_y_mm = cl.nearest_y_mm;
    d.range_mm = std::hypot(d.robot_x_mm, d.robot_y_mm);
    d.bearing_deg = static_cast<float>(std::atan2(d.robot_y_mm, d.robot_x_mm) * 180.0 / std::numbers::pi);
    if (pose) {
      d.has_field = true;
      d.field_x_mm = pose->x_mm + cos_h * d.robot_x_mm - sin_h * d.robot_y_mm;
      d.field_y_mm = pose->y_mm + sin_h * d.robot_x_mm + cos_h * d.robot_y_mm;
    }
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
