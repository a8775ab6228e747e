// Stage 3b: keep the vertices of objects standing on the field; builds the binary mask and the point matrix.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "kp/depth_model.hpp"
#include "kp/mount.hpp"
#include "kp/types.hpp"

namespace kp {

/// An axis-aligned box (mm) in the robot frame (self-mask) or the field frame (static map).
struct Box3 {
  float x_min = 0, x_max = 0;  ///< mm
  float y_min = 0, y_max = 0;  ///< mm
  float z_min = 0, z_max = 0;  ///< mm (heights above the floor)
  /// A static-map box of one team's start area: masked only for the robot of that colour (0 red, 1 blue,
  /// the team switch's values); -1: always.
  std::int8_t team = -1;
  bool contains(float x, float y, float z) const {
    return x >= x_min && x <= x_max && y >= y_min && y <= y_max && z >= z_min && z <= z_max;
  }
};

inline constexpr std::size_t kMaxBoxes = 16;  ///< self-mask and static-map boxes, each at most

/// Parameters of the validity test (paper section 4.1, widened with margins).
struct FieldFilterConfig {
  double field_length_mm = 3000.0;        ///< playing area along field x (mm)
  double field_width_mm = 2100.0;         ///< playing area along field y (mm)
  double margin_mm = 40.0;                ///< points closer than this to the border are dropped (mm)
  double floor_margin_mm = 15.0;          ///< points must be this far above the floor (mm; the paper: 0)
  double max_height_mm = 360.0;           ///< points higher than this are dropped (mm; the paper: 350)
  double no_pose_max_range_mm = 3500.0;   ///< without a pose: keep x in (0, this] (mm)
  double no_pose_half_width_mm = 1500.0;  ///< without a pose: keep |y| <= this (mm)
  double static_map_inflate_mm = 30.0;    ///< static-map boxes grow by this in x and y (pose error, mm)
  bool walls_enabled = true;              ///< with a pose: find each border's face and cut in front of it
  double wall_height_mm = 70.0;           ///< border height (mm; Eurobot 2011: 70, unconfirmed)
  double wall_search_mm = 150.0;          ///< look for a face within this of where the pose puts it (mm)
  double wall_clearance_mm = 20.0;        ///< drop points closer than this to a face found (mm)
  double wall_clearance_raw = 2.0;        ///< ... or this many raw depth steps at the point's depth (raw)
  int wall_min_points = 60;               ///< a face needs this many samples (every 2nd row and column)
  std::vector<Box3> self_mask;            ///< robot-frame boxes of our own robot (gripper, carried pawn)
  std::vector<Box3> static_map;           ///< field-frame boxes of fixed field parts
  int team = -1;  ///< the robot's colour (0 red, 1 blue; -1 unknown: boxes of one team are not applied)
};

/// Where a border wall's face was seen, relative to where the pose puts it.
struct WallEstimate {
  bool found = false;  ///< enough samples formed a face
  float offset_mm =
      0.0f;  ///< face position, inward from the nominal border (mm; + = pose puts us too far out)
  std::uint32_t points = 0;  ///< samples in the face's peak
};

/// The four borders: field x = 0, x = length, y = 0, y = width.
inline constexpr int kBorders = 4;
inline constexpr const char* kBorderNames[kBorders] = {"x_min", "x_max", "y_min", "y_max"};

/// Counters of one filter pass.
struct FilterStats {
  std::uint32_t valid_depth = 0;    ///< pixels with a valid depth
  std::uint32_t in_height = 0;      ///< ... and within the height band
  std::uint32_t kept = 0;           ///< ... and in the field, outside the masks: the mask pixels
  std::uint32_t self_masked = 0;    ///< dropped by the self-mask
  std::uint32_t static_masked = 0;  ///< dropped by the static map
  std::uint32_t wall_masked = 0;    ///< dropped in front of a wall face that was found
  WallEstimate walls[kBorders];     ///< per border (with a pose and walls_enabled)
};

/// Robot-frame x, y and height above a fitted floor of any pixel at any depth, from one column term and one
/// row term per coordinate: the ray of pixel (u, v) is R (x_u, y_v, -1), linear in x_u (paper 3.2-3.3, with
/// the fitted floor as the height reference). Built once per frame (about 2 us); no per-pixel table is read.
struct PixelGeometry {
  float ox = 0, oy = 0, h0 = 0;                 ///< sensor origin x, y and its height above the floor (mm)
  float ax = 0, ay = 0, ah = 0;                 ///< change of the ray's x, y and height per unit of x_u (1)
  std::array<float, kHeight> bx{}, by{}, bh{};  ///< the ray's x, y and height at x_u = 0, per row (1)
  const float* xu = nullptr;                    ///< x_u per column (the depth model's table)

  PixelGeometry() = default;
  PixelGeometry(const DepthModel& model, const RobotRays& rays, const FloorPlane& floor);
  /// The ray's rise per mm of depth at pixel (u, v) (mm / mm).
  float rise(int u, int v) const { return xu[u] * ah + bh[static_cast<std::size_t>(v)]; }
  /// The vertex of pixel (u, v) at optical depth d (mm).
  Vertex vertex(int u, int v, float d) const {
    const float c = xu[u];
    const auto r = static_cast<std::size_t>(v);
    return {ox + d * (c * ax + bx[r]), oy + d * (c * ay + by[r]), h0 + d * (c * ah + bh[r]), d};
  }
};

/// What the filter reads of one frame.
struct FilterInput {
  const std::uint16_t* raw;           ///< 640 x 480 raw disparity
  const DepthModel& model;            ///< raw -> depth and rays
  const RobotRays& rays;              ///< the mount: camera rays in the robot frame
  const FloorPlane& floor;            ///< heights are measured above it
  const std::optional<Pose2D>& pose;  ///< the robot's pose (none: the no-pose window)
};

/// Where the filter writes.
struct FilterOutput {
  MaskRow* bits;                 ///< kHeight row bitsets: the mask
  VertexImage& vertices;         ///< the organised point matrix (meaningful at mask pixels only)
  std::uint8_t* mask = nullptr;  ///< also the mask as bytes 0 / 1 (kPixels), unless null
};

/// Builds the mask and the organised point matrix (paper section 4.1).
FilterStats filter_field(const FilterInput& in, const FieldFilterConfig& cfg, const FilterOutput& out);
/// filter_field() as built for x86-64-v3 (the default x86 build's AVX2 copy; simd::avx2_active() picks it).
FilterStats filter_field_avx2(const FilterInput& in, const FieldFilterConfig& cfg, const FilterOutput& out);

/// The mask bytes 0 / 1 of kHeight row bitsets.
void mask_bytes_from_bits(const MaskRow* bits, std::uint8_t* mask);

/// A robot pose with its heading's cosine and sine: points between the robot frame and the field frame.
struct PoseTransform {
  Pose2D pose;
  float cos_h, sin_h;  ///< of pose.heading_rad (float, as every caller computed them)
  explicit PoseTransform(const Pose2D& p)
      : pose(p), cos_h(std::cos(p.heading_rad)), sin_h(std::sin(p.heading_rad)) {}
  /// Robot-frame (x, y) to the field frame (mm).
  void to_field(float rx, float ry, float& fx, float& fy) const {
    fx = pose.x_mm + cos_h * rx - sin_h * ry;
    fy = pose.y_mm + sin_h * rx + cos_h * ry;
  }
  /// Field-frame (x, y) to the robot frame (mm; the inverse of to_field).
  void to_robot(float fx, float fy, float& rx, float& ry) const {
    const float dx = fx - pose.x_mm, dy = fy - pose.y_mm;
    rx = cos_h * dx + sin_h * dy;
    ry = -sin_h * dx + cos_h * dy;
  }
};

}  // namespace kp
