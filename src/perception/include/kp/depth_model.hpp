// Stage 1: raw 11-bit disparity to metric depth and per-pixel camera rays (paper section 3.2, "Kreylos").
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "kp/types.hpp"

namespace kp {

/// Per-device constants of the Kinect v1 depth model (defaults: the paper's).
struct DeviceConstants {
  double depth_scale_cm = 34400.0;   ///< D = depth_scale_cm / (depth_offset_raw - raw) (cm * raw units)
  double depth_offset_raw = 1090.0;  ///< raw value at infinite depth (raw units)
  double focal_px = 560.0;           ///< focal length (px)
  double cx_px = 320.0;              ///< principal point column (px)
  double cy_px = 240.0;              ///< principal point row (px)
  bool mirrored = false;             ///< true if the driver delivers horizontally mirrored images
  double min_depth_mm = 500.0;       ///< depths below this are invalid (mm)
  double max_depth_mm = 4000.0;      ///< depths above this are invalid (mm)
};

/// Lookup tables: depth per raw value and a camera-frame ray per pixel (camera X right, Y up, looking -Z).
class DepthModel {
 public:
  explicit DepthModel(const DeviceConstants& c);

  /// Optical-axis depth of a raw value (mm); 0 for invalid raw values (2047, >= offset, outside range). A
  /// valid entry is depth_scale_f() / (depth_offset_f() - raw) in float: code that divides eight at a time
  /// gets the same floats.
  float depth_mm(std::uint16_t raw) const { return depth_lut_[raw & 2047u]; }
  /// 10 depth_scale_cm as a float (mm * raw units).
  float depth_scale_f() const { return static_cast<float>(10.0 * c_.depth_scale_cm); }
  /// depth_offset_raw as a float (raw units).
  float depth_offset_f() const { return static_cast<float>(c_.depth_offset_raw); }

  /// Camera-frame ray of pixel (u, v) scaled so that its Z component is -1: point = depth * ray.
  Vec3f camera_ray(int u, int v) const;

  /// Camera-frame point of pixel (u, v) at raw value raw (mm); depth 0 means invalid.
  Vec3f camera_point(int u, int v, std::uint16_t raw) const;

  const DeviceConstants& constants() const { return c_; }

  /// Raw value (possibly fractional) that gives depth depth_mm: the inverse of the paper's model.
  double raw_for_depth(double depth_mm) const;
  /// Every valid raw value lies in [raw_valid_min(), raw_valid_max()] (depth_mm() is 0 outside).
  std::uint16_t raw_valid_min() const { return raw_min_; }
  std::uint16_t raw_valid_max() const { return raw_max_; }
  /// Camera ray X / D of each column and Y / D of each row (the ray of (u, v) is (x[u], y[v], -1)).
  const float* ray_x_table() const { return ray_x_.data(); }
  const float* ray_y_table() const { return ray_y_.data(); }
  /// The smallest and the largest X / D over the columns (1).
  float ray_x_min() const { return ray_x_min_; }
  float ray_x_max() const { return ray_x_max_; }

 private:
  DeviceConstants c_;
  std::array<float, 2048> depth_lut_{};
  std::vector<float> ray_x_;                 ///< X / D per column (the ray only depends on u)
  std::vector<float> ray_y_;                 ///< Y / D per row
  float ray_x_min_ = 0, ray_x_max_ = 0;      ///< range of ray_x_ (1)
  std::uint16_t raw_min_ = 1, raw_max_ = 0;  ///< valid raw range (empty if min > max)
};

}  // namespace kp
