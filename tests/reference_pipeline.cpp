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

namespace {

// Every pixel's vertex by the per-pixel formulas, and whether it has a depth.
struct AllVertices {
  std::vector<Vertex> v = std::vector<Vertex>(kPixels);
  std::vector<bool> valid = std::vector<bool>(kPixels, false);
};

// What the reference's steps share: the config, the pose in the field and the field's size.
struct RefContext {
  const Config& cfg;
  const std::optional<Pose2D>& pose;
  PoseTransform tf;
  float length, width;
  void to_field(const Vertex& q, float& fx, float& fy) const { tf.to_field(q.x_mm, q.y_mm, fx, fy); }
  float inward(float fx, float fy, int b) const {
    return b == 0 ? fx : b == 1 ? length - fx : b == 2 ? fy : width - fy;
  }
};

AllVertices all_vertices(const std::uint16_t* raw, const DepthModel& model, const PixelGeometry& g) {
  AllVertices all;
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const int i = v * kWidth + u;
      const float d = model.depth_mm(raw[i]);
      all.valid[static_cast<std::size_t>(i)] = d > 0.0f;
      if (d > 0.0f) all.v[static_cast<std::size_t>(i)] = g.vertex(u, v, d);
    }
  }
  return all;
}

// One border's histogram of wall-top samples (every 2nd row and column) by inward distance.
std::vector<int> wall_histogram(const RefContext& c, const AllVertices& all, int b, float search, int bins) {
  const FieldFilterConfig& fc = c.cfg.field;
  std::vector<int> hist(static_cast<std::size_t>(bins), 0);
  for (int v = 0; v < kHeight; v += 2) {
    for (int u = 0; u < kWidth; u += 2) {
      const auto i = static_cast<std::size_t>(v * kWidth + u);
      const float h = all.v[i].h_mm;
      if (!all.valid[i] || h < static_cast<float>(fc.wall_height_mm) - 15.0f ||
          h > static_cast<float>(fc.wall_height_mm) + 10.0f)
        continue;
      float fx, fy;
      c.to_field(all.v[i], fx, fy);
      const float s = c.inward(fx, fy, b);
      const int k = static_cast<int>((s + search) / 5.0f);
      if (s >= -search && s <= search && k >= 0 && k < bins) ++hist[static_cast<std::size_t>(k)];
    }
  }
  return hist;
}

// Wall faces: wall-top samples on every 2nd row and column, histogram per border, centroid of the peak.
void wall_faces(const RefContext& c, const AllVertices& all, ReferenceFrame& out) {
  const FieldFilterConfig& fc = c.cfg.field;
  const auto search = static_cast<float>(fc.wall_search_mm);
  const float bin_mm = 5.0f;
  const int bins = std::min(128, static_cast<int>(2.0f * search / bin_mm) + 1);
  for (int b = 0; b < kBorders; ++b) {
    const std::vector<int> hist = wall_histogram(c, all, b, search, bins);
    const auto peak = static_cast<int>(std::max_element(hist.begin(), hist.end()) - hist.begin());
    const auto at = [&](int k) { return k >= 0 && k < bins ? hist[static_cast<std::size_t>(k)] : 0; };
    const int around = at(peak - 1) + at(peak) + at(peak + 1);
    if (around < fc.wall_min_points) continue;
    double sum = 0.0, n = 0.0;
    for (int k = peak - 3; k <= peak + 3; ++k) {
      sum += at(k) * (k + 0.5);
      n += at(k);
    }
    out.walls[b] = {true, -search + static_cast<float>(sum / n) * bin_mm, static_cast<std::uint32_t>(around)};
  }
}

// The validity test of one vertex in the height band (paper 4.1 with this project's margins).
bool keep_vertex(const RefContext& c, const Vertex& q, const ReferenceFrame& out) {
  const FieldFilterConfig& fc = c.cfg.field;
  bool keep = true;
  if (c.pose) {
    float fx, fy;
    c.to_field(q, fx, fy);
    const auto clear_per_mm2 =
        static_cast<float>(fc.wall_clearance_raw / (10.0 * c.cfg.device.depth_scale_cm));
    const float clear =
        std::max(static_cast<float>(fc.wall_clearance_mm), q.depth_mm * q.depth_mm * clear_per_mm2);
    for (int b = 0; b < kBorders; ++b) {
      const float s = c.inward(fx, fy, b);
      if (out.walls[b].found ? s < out.walls[b].offset_mm + clear : s < static_cast<float>(fc.margin_mm))
        keep = false;
    }
    const auto infl = static_cast<float>(fc.static_map_inflate_mm);
    for (const Box3& bx : fc.static_map)
      if (fx >= bx.x_min - infl && fx <= bx.x_max + infl && fy >= bx.y_min - infl && fy <= bx.y_max + infl &&
          q.h_mm >= bx.z_min && q.h_mm <= bx.z_max)
        keep = false;
  } else {
    keep = q.x_mm > 0.0f && q.x_mm <= static_cast<float>(fc.no_pose_max_range_mm) &&
           std::fabs(q.y_mm) <= static_cast<float>(fc.no_pose_half_width_mm);
  }
  for (const Box3& bx : fc.self_mask)
    if (bx.contains(q.x_mm, q.y_mm, q.h_mm)) keep = false;
  return keep;
}

void validity(const RefContext& c, const AllVertices& all, ReferenceFrame& out) {
  const FieldFilterConfig& fc = c.cfg.field;
  for (int i = 0; i < kPixels; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Vertex& q = all.v[k];
    if (!all.valid[k] ||
        !(q.h_mm > static_cast<float>(fc.floor_margin_mm) && q.h_mm <= static_cast<float>(fc.max_height_mm)))
      continue;
    if (!keep_vertex(c, q, out)) continue;
    out.mask[k] = 1;
    out.vertices[k] = q;
  }
}

// Pixel-level union-find over 4-neighbours that pass the 3D test (paper 4.2); the components in raster order
// of their first pixel, statistics pixel by pixel, and each pixel's component.
std::vector<Cluster> pixel_components(const Config& cfg, const ReferenceFrame& out, std::vector<int>& comp) {
  UnionFind uf(kPixels);
  const double s = cfg.device.depth_scale_cm;
  const auto at = [&](int i) { return static_cast<std::size_t>(i); };
  for (int i = 0; i < kPixels; ++i) {
    if (!out.mask[at(i)]) continue;
    const Vertex& q = out.vertices[at(i)];
    const int u = i % kWidth, v = i / kWidth;
    if (u > 0 && out.mask[at(i - 1)] && close_enough(out.vertices[at(i - 1)], q, cfg.label, s))
      uf.unite(i - 1, i);
    if (v > 0 && out.mask[at(i - kWidth)] && close_enough(out.vertices[at(i - kWidth)], q, cfg.label, s))
      uf.unite(i - kWidth, i);
  }
  std::vector<int> comp_of_root(kPixels, -1);
  comp.assign(kPixels, -1);
  std::vector<Cluster> parts;
  for (int i = 0; i < kPixels; ++i) {
    if (!out.mask[at(i)]) continue;
    int& c = comp_of_root[at(uf.find(i))];
    if (c < 0) {
      c = static_cast<int>(parts.size());
      parts.emplace_back();
    }
    comp[at(i)] = c;
    parts[static_cast<std::size_t>(c)].add(out.vertices[at(i)]);
  }
  return parts;
}

// Stacked parts: every pair, the upper starting within the gap of the lower's top and its centre over the
// lower's grown footprint. Returns each part's final cluster.
std::vector<int> stacked(const LabelConfig& lc, const std::vector<Cluster>& parts, std::size_t& clusters) {
  UnionFind stack(parts.size());
  const auto gap = static_cast<float>(lc.stack_gap_mm), mg = static_cast<float>(lc.stack_margin_mm);
  const auto min_px = static_cast<std::uint32_t>(lc.stack_min_pixels);
  for (std::size_t i = 0; i < parts.size(); ++i) {
    for (std::size_t j = i + 1; j < parts.size(); ++j) {
      const Cluster &a = parts[i], &b = parts[j];
      const Cluster& up = a.min_h_mm > b.min_h_mm ? a : b;
      const Cluster& low = a.min_h_mm > b.min_h_mm ? b : a;
      if (a.pixels < min_px || b.pixels < min_px || std::fabs(up.min_h_mm - low.max_h_mm) > gap) continue;
      if (up.mean_x() < low.min_x_mm - mg || up.mean_x() > low.max_x_mm + mg ||
          up.mean_y() < low.min_y_mm - mg || up.mean_y() > low.max_y_mm + mg)
        continue;
      stack.unite(static_cast<int>(i), static_cast<int>(j));
    }
  }
  std::vector<int> final_of(parts.size(), -1);
  clusters = 0;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const auto r = static_cast<std::size_t>(stack.find(static_cast<int>(i)));
    if (final_of[r] < 0) final_of[r] = static_cast<int>(clusters++);
    final_of[i] = final_of[r];
  }
  return final_of;
}

// Each mask pixel's final cluster, the clusters' statistics, and the runs of equal labels.
void final_labels(const std::vector<int>& comp, const std::vector<int>& final_of, std::size_t clusters,
                  ReferenceFrame& out) {
  out.clusters.assign(clusters, Cluster{});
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
}

}  // namespace

ReferenceFrame reference_frame(const std::uint16_t* raw, const Config& cfg, const FloorPlane& floor,
                               const std::optional<Pose2D>& pose, const Attitude& aimed) {
  const DepthModel model(cfg.device);
  MountConfig mount = cfg.mount;
  mount.pitch_deg = aimed.pitch_deg;
  mount.roll_deg = aimed.roll_deg;
  const RobotRays rays(model, mount);
  const PixelGeometry g(model, rays, floor);
  const RefContext c{cfg, pose, PoseTransform(pose.value_or(Pose2D{})),
                     static_cast<float>(cfg.field.field_length_mm),
                     static_cast<float>(cfg.field.field_width_mm)};
  ReferenceFrame out;
  out.mask.assign(kPixels, 0);
  out.vertices.assign(kPixels, Vertex{});
  const AllVertices all = all_vertices(raw, model, g);
  if (pose && cfg.field.walls_enabled) wall_faces(c, all, out);
  validity(c, all, out);
  std::vector<int> comp;
  const std::vector<Cluster> parts = pixel_components(cfg, out, comp);
  std::size_t clusters = 0;
  const std::vector<int> final_of = stacked(cfg.label, parts, clusters);
  final_labels(comp, final_of, clusters, out);
  return out;
}

}  // namespace kp
