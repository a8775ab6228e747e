// Stage 3b: per-pixel validity (paper section 4.1): height above the fitted floor, inside the field, not
// masked.
#include "kp/field_filter.hpp"

#include <algorithm>
#include <cmath>

#include "kp/floor_fit.hpp"

namespace kp {

namespace {

constexpr float kWallBin = 5.0f;  // histogram bin of the face search (mm)
constexpr int kMaxWallBins = 128;

// Inward distance of a field point from each border (mm).
inline void border_distances(float fx, float fy, float length, float width, float s[kBorders]) {
  s[0] = fx;
  s[1] = length - fx;
  s[2] = fy;
  s[3] = width - fy;
}

// Finds the border walls' faces: samples at the walls' top heights, binned by inward distance from each
// border where the pose puts it; the face is the centroid of the histogram's peak.
void find_walls(const std::uint16_t* raw, const DepthModel& model, const RobotRays& rays,
                const FloorPlane& floor, const FieldFilterConfig& cfg, const Pose2D& pose,
                WallEstimate walls[kBorders]) {
  const float inv_norm = 1.0f / std::sqrt(1.0f + floor.a * floor.a + floor.b * floor.b);
  const float search = static_cast<float>(cfg.wall_search_mm);
  const int bins = std::min(kMaxWallBins, static_cast<int>(2.0f * search / kWallBin) + 1);
  int hist[kBorders][kMaxWallBins] = {};
  const float h_lo = static_cast<float>(cfg.wall_height_mm) - 15.0f;
  const float h_hi = static_cast<float>(cfg.wall_height_mm) + 10.0f;
  const float length = static_cast<float>(cfg.field_length_mm),
              width = static_cast<float>(cfg.field_width_mm);
  const float c = std::cos(pose.heading_rad), sn = std::sin(pose.heading_rad);
  for (int v = 0; v < kHeight; v += 2) {
    for (int u = 0; u < kWidth; u += 2) {
      const int i = v * kWidth + u;
      const float d = model.depth_mm(raw[i]);
      if (d <= 0.0f) continue;
      const Vec3f p = rays.point(i, d);
      const float h = height_above(floor, inv_norm, p);
      if (h < h_lo || h > h_hi) continue;
      float fx, fy, s[kBorders];
      robot_to_field(pose, p.x, p.y, c, sn, fx, fy);
      border_distances(fx, fy, length, width, s);
      for (int b = 0; b < kBorders; ++b) {
        if (s[b] < -search || s[b] > search) continue;
        const int bin = static_cast<int>((s[b] + search) / kWallBin);
        if (bin >= 0 && bin < bins) ++hist[b][bin];
      }
    }
  }
  for (int b = 0; b < kBorders; ++b) {
    int peak = 0;
    for (int k = 1; k < bins; ++k)
      if (hist[b][k] > hist[b][peak]) peak = k;
    // three bins around the peak hold the face's samples
    const int around =
        hist[b][peak] + (peak > 0 ? hist[b][peak - 1] : 0) + (peak + 1 < bins ? hist[b][peak + 1] : 0);
    walls[b] = {};
    if (around < cfg.wall_min_points) continue;
    // the face: centroid of the bins around the peak (depth noise spreads it symmetrically)
    double sum = 0.0, n = 0.0;
    for (int k = std::max(0, peak - 3); k <= std::min(bins - 1, peak + 3); ++k) {
      sum += static_cast<double>(hist[b][k]) * (k + 0.5);
      n += hist[b][k];
    }
    walls[b].found = true;
    walls[b].offset_mm = -search + static_cast<float>(sum / n) * kWallBin;
    walls[b].points = static_cast<std::uint32_t>(around);
  }
}

}  // namespace

FilterStats filter_field(const std::uint16_t* raw, const DepthModel& model, const RobotRays& rays,
                         const FloorPlane& floor, const FieldFilterConfig& cfg,
                         const std::optional<Pose2D>& pose, std::uint8_t* mask, Vertex* vertices) {
  FilterStats st;
  const float inv_norm = 1.0f / std::sqrt(1.0f + floor.a * floor.a + floor.b * floor.b);
  const float h_lo = static_cast<float>(cfg.floor_margin_mm);
  const float h_hi = static_cast<float>(cfg.max_height_mm);
  const float m = static_cast<float>(cfg.margin_mm);
  const float fx_lo = m, fx_hi = static_cast<float>(cfg.field_length_mm) - m;
  const float fy_lo = m, fy_hi = static_cast<float>(cfg.field_width_mm) - m;
  const float range = static_cast<float>(cfg.no_pose_max_range_mm);
  const float half_w = static_cast<float>(cfg.no_pose_half_width_mm);
  const float inflate = static_cast<float>(cfg.static_map_inflate_mm);
  const float cos_h = pose ? std::cos(pose->heading_rad) : 1.0f;
  const float sin_h = pose ? std::sin(pose->heading_rad) : 0.0f;
  const float length = static_cast<float>(cfg.field_length_mm),
              width = static_cast<float>(cfg.field_width_mm);
  if (pose && cfg.walls_enabled) find_walls(raw, model, rays, floor, cfg, *pose, st.walls);
  // with a face found, points must stay clear of it (by mm or raw steps); otherwise the margin applies
  float face[kBorders];
  bool any_wall = false;
  for (int b = 0; b < kBorders; ++b) {
    face[b] = st.walls[b].found ? st.walls[b].offset_mm : -1e9f;
    any_wall = any_wall || st.walls[b].found;
  }
  const float clear_mm = static_cast<float>(cfg.wall_clearance_mm);
  const float clear_per_mm2 =
      static_cast<float>(cfg.wall_clearance_raw / (10.0 * model.constants().depth_scale_cm));

  for (int i = 0; i < kPixels; ++i) {
    mask[i] = 0;
    const float d = model.depth_mm(raw[i]);
    if (d <= 0.0f) continue;
    ++st.valid_depth;
    const Vec3f p = rays.point(i, d);
    const float h = height_above(floor, inv_norm, p);
    if (!(h > h_lo && h <= h_hi)) continue;  // paper: y > 0 and y <= 35 cm
    ++st.in_height;
    if (pose) {
      float fx, fy;
      robot_to_field(*pose, p.x, p.y, cos_h, sin_h, fx, fy);
      if (any_wall) {
        float sb[kBorders];
        border_distances(fx, fy, length, width, sb);
        const float clear = std::max(clear_mm, d * d * clear_per_mm2);
        bool near_wall = false;
        for (int b = 0; b < kBorders; ++b) near_wall = near_wall || sb[b] < face[b] + clear;
        if (near_wall) {
          ++st.wall_masked;
          continue;
        }
        // a border whose face was found replaces the margin on that side
        if ((!st.walls[0].found && fx < fx_lo) || (!st.walls[1].found && fx > fx_hi) ||
            (!st.walls[2].found && fy < fy_lo) || (!st.walls[3].found && fy > fy_hi))
          continue;
      } else if (fx < fx_lo || fx > fx_hi || fy < fy_lo || fy > fy_hi) {
        continue;
      }
      bool hit = false;
      for (const Box3& b : cfg.static_map) {
        if (fx >= b.x_min - inflate && fx <= b.x_max + inflate && fy >= b.y_min - inflate &&
            fy <= b.y_max + inflate && h >= b.z_min && h <= b.z_max) {
          hit = true;
          break;
        }
      }
      if (hit) {
        ++st.static_masked;
        continue;
      }
    } else if (p.x <= 0.0f || p.x > range || std::fabs(p.y) > half_w) {
      continue;
    }
    bool self = false;
    for (const Box3& b : cfg.self_mask) {
      if (b.contains(p.x, p.y, h)) {
        self = true;
        break;
      }
    }
    if (self) {
      ++st.self_masked;
      continue;
    }
    mask[i] = 1;
    vertices[i] = {p.x, p.y, h, d};
    ++st.kept;
  }
  return st;
}

}  // namespace kp
