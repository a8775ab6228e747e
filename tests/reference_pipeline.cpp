// A straightforward reference of the pipeline's fast paths, written separately (see reference_pipeline.hpp).
#include "reference_pipeline.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "kp/depth_model.hpp"
#include "kp/mount.hpp"

namespace kp {

namespace {

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int i) {
    while (parent[static_cast<std::size_t>(i)] != i) i = parent[static_cast<std::size_t>(i)];
    return i;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
  }
};

// The paper's 2 cm per axis, widened to 2 raw steps at the larger depth (labeling.hpp states the rule).
bool close_enough(const Vertex& a, const Vertex& b, const LabelConfig& lc, double scale_cm) {
  const float d = std::max(a.depth_mm, b.depth_mm);
  const auto per_mm2 = static_cast<float>(lc.join_tolerance_raw / (10.0 * scale_cm));
  const float tol = std::max(static_cast<float>(lc.join_tolerance_mm), d * d * per_mm2);
  return std::fabs(a.x_mm - b.x_mm) <= tol && std::fabs(a.y_mm - b.y_mm) <= tol &&
         std::fabs(a.h_mm - b.h_mm) <= tol;
}

}  // namespace

ReferenceFrame reference_frame(const std::uint16_t* raw, const Config& cfg, const FloorPlane& floor,
                               const std::optional<Pose2D>& pose) {
  const DepthModel model(cfg.device);
  const RobotRays rays(model, cfg.mount);
  const PixelGeometry g(model, rays, floor);
  const FieldFilterConfig& fc = cfg.field;
  ReferenceFrame out;
  out.mask.assign(kPixels, 0);
  out.vertices.assign(kPixels, Vertex{});
  std::vector<Vertex> all(kPixels);
  std::vector<bool> valid(kPixels, false);
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const int i = v * kWidth + u;
      const float d = model.depth_mm(raw[i]);
      valid[static_cast<std::size_t>(i)] = d > 0.0f;
      if (d > 0.0f) all[static_cast<std::size_t>(i)] = g.vertex(u, v, d);
    }
  }
  const PoseTransform tf(pose.value_or(Pose2D{}));
  const auto to_field = [&](const Vertex& q, float& fx, float& fy) { tf.to_field(q.x_mm, q.y_mm, fx, fy); };
  const auto length = static_cast<float>(fc.field_length_mm), width = static_cast<float>(fc.field_width_mm);
  const auto inward = [&](float fx, float fy, int b) {
    return b == 0 ? fx : b == 1 ? length - fx : b == 2 ? fy : width - fy;
  };

  // Wall faces: wall-top samples on every 2nd row and column, histogram per border, centroid of the peak.
  if (pose && fc.walls_enabled) {
    const auto search = static_cast<float>(fc.wall_search_mm);
    const float bin_mm = 5.0f;
    const int bins = std::min(128, static_cast<int>(2.0f * search / bin_mm) + 1);
    for (int b = 0; b < kBorders; ++b) {
      std::vector<int> hist(static_cast<std::size_t>(bins), 0);
      for (int v = 0; v < kHeight; v += 2) {
        for (int u = 0; u < kWidth; u += 2) {
          const auto i = static_cast<std::size_t>(v * kWidth + u);
          if (!valid[i]) continue;
          const float h = all[i].h_mm;
          if (h < static_cast<float>(fc.wall_height_mm) - 15.0f ||
              h > static_cast<float>(fc.wall_height_mm) + 10.0f)
            continue;
          float fx, fy;
          to_field(all[i], fx, fy);
          const float s = inward(fx, fy, b);
          if (s < -search || s > search) continue;
          const int k = static_cast<int>((s + search) / bin_mm);
          if (k >= 0 && k < bins) ++hist[static_cast<std::size_t>(k)];
        }
      }
      const auto peak = static_cast<int>(std::max_element(hist.begin(), hist.end()) - hist.begin());
      const auto at = [&](int k) { return k >= 0 && k < bins ? hist[static_cast<std::size_t>(k)] : 0; };
      const int around = at(peak - 1) + at(peak) + at(peak + 1);
      if (around < fc.wall_min_points) continue;
      double sum = 0.0, n = 0.0;
      for (int k = peak - 3; k <= peak + 3; ++k) {
        sum += at(k) * (k + 0.5);
        n += at(k);
      }
      out.walls[b] = {true, -search + static_cast<float>(sum / n) * bin_mm,
                      static_cast<std::uint32_t>(around)};
    }
  }

  // The validity test of each pixel (paper 4.1 with this project's margins).
  const auto clear_per_mm2 = static_cast<float>(fc.wall_clearance_raw / (10.0 * cfg.device.depth_scale_cm));
  const auto m = static_cast<float>(fc.margin_mm);
  const auto infl = static_cast<float>(fc.static_map_inflate_mm);
  for (int i = 0; i < kPixels; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (!valid[k]) continue;
    const Vertex& q = all[k];
    if (!(q.h_mm > static_cast<float>(fc.floor_margin_mm) && q.h_mm <= static_cast<float>(fc.max_height_mm)))
      continue;
    bool keep = true;
    if (pose) {
      float fx, fy;
      to_field(q, fx, fy);
      const float clear =
          std::max(static_cast<float>(fc.wall_clearance_mm), q.depth_mm * q.depth_mm * clear_per_mm2);
      for (int b = 0; b < kBorders; ++b) {
        const float s = inward(fx, fy, b);
        if (out.walls[b].found ? s < out.walls[b].offset_mm + clear : s < m) keep = false;
      }
      for (const Box3& bx : fc.static_map)
        if (fx >= bx.x_min - infl && fx <= bx.x_max + infl && fy >= bx.y_min - infl &&
            fy <= bx.y_max + infl && q.h_mm >= bx.z_min && q.h_mm <= bx.z_max)
          keep = false;
    } else {
      keep = q.x_mm > 0.0f && q.x_mm <= static_cast<float>(fc.no_pose_max_range_mm) &&
             std::fabs(q.y_mm) <= static_cast<float>(fc.no_pose_half_width_mm);
    }
    for (const Box3& bx : fc.self_mask)
      if (bx.contains(q.x_mm, q.y_mm, q.h_mm)) keep = false;
    if (keep) {
      out.mask[k] = 1;
      out.vertices[k] = q;
    }
  }

  // Pixel-level union-find over 4-neighbours that pass the 3D test (paper 4.2).
  UnionFind uf(kPixels);
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const int i = v * kWidth + u;
      if (!out.mask[static_cast<std::size_t>(i)]) continue;
      const Vertex& q = out.vertices[static_cast<std::size_t>(i)];
      const double s = cfg.device.depth_scale_cm;
      if (u > 0 && out.mask[static_cast<std::size_t>(i - 1)] &&
          close_enough(out.vertices[static_cast<std::size_t>(i - 1)], q, cfg.label, s))
        uf.unite(i - 1, i);
      if (v > 0 && out.mask[static_cast<std::size_t>(i - kWidth)] &&
          close_enough(out.vertices[static_cast<std::size_t>(i - kWidth)], q, cfg.label, s))
        uf.unite(i - kWidth, i);
    }
  }
  // Components in raster order of their first pixel, statistics pixel by pixel.
  std::vector<int> comp_of_root(kPixels, -1);
  std::vector<int> comp(kPixels, -1);
  std::vector<Cluster> parts;
  for (int i = 0; i < kPixels; ++i) {
    if (!out.mask[static_cast<std::size_t>(i)]) continue;
    const int r = uf.find(i);
    int& c = comp_of_root[static_cast<std::size_t>(r)];
    if (c < 0) {
      c = static_cast<int>(parts.size());
      parts.emplace_back();
    }
    comp[static_cast<std::size_t>(i)] = c;
    parts[static_cast<std::size_t>(c)].add(out.vertices[static_cast<std::size_t>(i)]);
  }
  // Stacked parts: every pair, the upper starting within the gap of the lower's top and its centre over the
  // lower's grown footprint.
  UnionFind stack(parts.size());
  for (std::size_t i = 0; i < parts.size(); ++i) {
    for (std::size_t j = i + 1; j < parts.size(); ++j) {
      const Cluster &a = parts[i], &b = parts[j];
      if (a.pixels < static_cast<std::uint32_t>(cfg.label.stack_min_pixels) ||
          b.pixels < static_cast<std::uint32_t>(cfg.label.stack_min_pixels))
        continue;
      const Cluster& up = a.min_h_mm > b.min_h_mm ? a : b;
      const Cluster& low = a.min_h_mm > b.min_h_mm ? b : a;
      const auto gap = static_cast<float>(cfg.label.stack_gap_mm),
                 mg = static_cast<float>(cfg.label.stack_margin_mm);
      if (std::fabs(up.min_h_mm - low.max_h_mm) > gap) continue;
      if (up.mean_x() < low.min_x_mm - mg || up.mean_x() > low.max_x_mm + mg ||
          up.mean_y() < low.min_y_mm - mg || up.mean_y() > low.max_y_mm + mg)
        continue;
      stack.unite(static_cast<int>(i), static_cast<int>(j));
    }
  }
  std::vector<int> final_of(parts.size(), -1);
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const auto r = static_cast<std::size_t>(stack.find(static_cast<int>(i)));
    if (final_of[r] < 0) {
      final_of[r] = static_cast<int>(out.clusters.size());
      out.clusters.emplace_back();
    }
    final_of[i] = final_of[r];
  }
  out.label.assign(kPixels, -1);
  for (int i = 0; i < kPixels; ++i) {
    const int c = comp[static_cast<std::size_t>(i)];
    if (c < 0) continue;
    const int f = final_of[static_cast<std::size_t>(c)];
    out.label[static_cast<std::size_t>(i)] = f;
    out.clusters[static_cast<std::size_t>(f)].add(out.vertices[static_cast<std::size_t>(i)]);
  }
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth;) {
      const int c = out.label[static_cast<std::size_t>(v * kWidth + u)];
      if (c < 0) {
        ++u;
        continue;
      }
      const int b = u;
      while (u < kWidth && out.label[static_cast<std::size_t>(v * kWidth + u)] == c) ++u;
      out.runs.push_back({static_cast<std::uint16_t>(v), static_cast<std::uint16_t>(b),
                          static_cast<std::uint16_t>(u), static_cast<std::uint32_t>(c)});
    }
  }
  return out;
}

}  // namespace kp
