// Stage 1: the paper's depth model D = 34400 / (1090 - raw) cm, X = (u - cx) D / f, Y = -(v - cy) D / f, Z =
// -D.
#include "kp/depth_model.hpp"

#include <algorithm>

namespace kp {

std::string_view class_name(ElementClass c) {
  switch (c) {
    case ElementClass::kPawn:
      return "pawn";
    case ElementClass::kTwoPawns:
      return "two_pawns";
    case ElementClass::kKing:
      return "king";
    case ElementClass::kKingOnPawn:
      return "king_on_pawn";
    case ElementClass::kKingOnTwoPawns:
      return "king_on_two_pawns";
    case ElementClass::kRobot:
      return "robot";
  }
  return "unknown";
}

DepthModel::DepthModel(const DeviceConstants& c) : c_(c), ray_x_(kWidth), ray_y_(kHeight) {
  const float scale = depth_scale_f(), offset = depth_offset_f();
  for (int raw = 0; raw < 2048; ++raw) {
    float d = 0.0f;
    const float denom = offset - static_cast<float>(raw);  // exact: small integers and the offset
    if (raw != kRawNoReading && denom > 0.0f) {
      const float depth = scale / denom;  // paper: d' = -raw/34400 + 1090/34400, D = 1/d'
      if (depth >= c_.min_depth_mm && depth <= c_.max_depth_mm) d = depth;
    }
    depth_lut_[static_cast<std::size_t>(raw)] = d;
  }
  // the interval holding every valid raw value
  int lo = -1, hi = -1;
  for (int raw = 0; raw < 2048; ++raw) {
    if (depth_lut_[static_cast<std::size_t>(raw)] > 0.0f) {
      if (lo < 0) lo = raw;
      hi = raw;
    }
  }
  if (lo >= 0) {
    raw_min_ = static_cast<std::uint16_t>(lo);
    raw_max_ = static_cast<std::uint16_t>(hi);
  }
  for (int u = 0; u < kWidth; ++u) {
    const int col = c_.mirrored ? (kWidth - 1 - u) : u;
    ray_x_[static_cast<std::size_t>(u)] = static_cast<float>((col - c_.cx_px) / c_.focal_px);
  }
  ray_x_min_ = *std::min_element(ray_x_.begin(), ray_x_.end());
  ray_x_max_ = *std::max_element(ray_x_.begin(), ray_x_.end());
  for (int v = 0; v < kHeight; ++v) {
    ray_y_[static_cast<std::size_t>(v)] = static_cast<float>(-(v - c_.cy_px) / c_.focal_px);
  }
}

Vec3f DepthModel::camera_ray(int u, int v) const {
  return {ray_x_[static_cast<std::size_t>(u)], ray_y_[static_cast<std::size_t>(v)], -1.0f};
}

Vec3f DepthModel::camera_point(int u, int v, std::uint16_t raw) const {
  const float d = depth_mm(raw);
  const Vec3f r = camera_ray(u, v);
  return {r.x * d, r.y * d, r.z * d};
}

double DepthModel::raw_for_depth(double depth_mm) const {
  return c_.depth_offset_raw - 10.0 * c_.depth_scale_cm / depth_mm;
}

}  // namespace kp
