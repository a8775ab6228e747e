// Stage 3b: per-pixel validity (paper section 4.1): height above the fitted floor, inside the field, not
// masked.
#include "kp/field_filter.hpp"

#include <cmath>

#include "kp/floor_fit.hpp"

namespace kp {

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
      if (fx < fx_lo || fx > fx_hi || fy < fy_lo || fy > fy_hi) continue;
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
