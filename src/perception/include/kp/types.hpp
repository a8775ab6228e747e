// Plain data types passed between the pipeline stages; every field carries its unit.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

namespace kp {

inline constexpr int kWidth = 640;                    ///< depth image columns (px)
inline constexpr int kHeight = 480;                   ///< depth image rows (px)
inline constexpr int kPixels = kWidth * kHeight;      ///< pixels per depth frame
inline constexpr std::uint16_t kRawNoReading = 2047;  ///< raw disparity meaning "no reading"
inline constexpr std::size_t kMaxDetections = 64;     ///< detections reported per frame, at most
inline constexpr int kRowWords = kWidth / 64;         ///< 64-bit words of one mask row as a bitset

/// A mask row as a bitset: bit u % 64 of word u / 64 is column u.
using MaskRow = std::array<std::uint64_t, kRowWords>;

/// A point in a right-handed metric frame (mm).
struct Vec3f {
  float x = 0.0f;  ///< mm
  float y = 0.0f;  ///< mm
  float z = 0.0f;  ///< mm
};

/// One vertex of the organised point matrix, in the robot frame with z measured above the floor.
struct Vertex {
  float x_mm = 0.0f;      ///< forward of the robot reference point (mm)
  float y_mm = 0.0f;      ///< left of the robot reference point (mm)
  float h_mm = 0.0f;      ///< height above the floor plane seen by the sensor (mm)
  float depth_mm = 0.0f;  ///< depth along the optical axis (mm); 0 = invalid
};

/// The organised point matrix as four planes of kPixels floats (structure of arrays: eight neighbouring
/// pixels' x, y, h or depth load as one vector each, with no transpose). Sized once at construction.
class VertexImage {
 public:
  VertexImage() : data_(4 * static_cast<std::size_t>(kPixels)) {}
  float* x_mm() { return data_.data(); }                    ///< forward, per pixel (mm)
  float* y_mm() { return data_.data() + kPixels; }          ///< left, per pixel (mm)
  float* h_mm() { return data_.data() + 2 * kPixels; }      ///< height above the floor, per pixel (mm)
  float* depth_mm() { return data_.data() + 3 * kPixels; }  ///< optical depth, per pixel (mm; 0 = invalid)
  const float* x_mm() const { return data_.data(); }
  const float* y_mm() const { return data_.data() + kPixels; }
  const float* h_mm() const { return data_.data() + 2 * kPixels; }
  const float* depth_mm() const { return data_.data() + 3 * kPixels; }
  /// The vertex of pixel i (i = v * kWidth + u).
  Vertex at(int i) const {
    const auto k = static_cast<std::size_t>(i);
    return {data_[k], data_[k + kPixels], data_[k + 2 * kPixels], data_[k + 3 * kPixels]};
  }
  void set(int i, const Vertex& p) {
    const auto k = static_cast<std::size_t>(i);
    data_[k] = p.x_mm;
    data_[k + kPixels] = p.y_mm;
    data_[k + 2 * kPixels] = p.h_mm;
    data_[k + 3 * kPixels] = p.depth_mm;
  }

 private:
  std::vector<float> data_;
};

/// The robot's pose in the field frame (origin at the red-side corner away from the start areas).
struct Pose2D {
  float x_mm = 0.0f;         ///< mm along the 3000 mm side
  float y_mm = 0.0f;         ///< mm along the 2100 mm side
  float heading_rad = 0.0f;  ///< counter-clockwise from field +x (rad)
};

/// Game element classes of Eurobot 2011 plus the enemy robot (paper section 4.3).
enum class ElementClass : std::uint8_t {
  kPawn = 0,
  kTwoPawns = 1,
  kKing = 2,
  kKingOnPawn = 3,
  kKingOnTwoPawns = 4,
  kRobot = 5,
};

/// The JSON / protocol name of a class ("pawn", "two_pawns", ...).
std::string_view class_name(ElementClass c);

/// One detected object.
struct Detection {
  ElementClass cls = ElementClass::kPawn;
  float robot_x_mm = 0.0f;       ///< centre, robot frame (mm)
  float robot_y_mm = 0.0f;       ///< centre, robot frame (mm)
  bool has_field = false;        ///< field-frame centre known (a pose was given)
  float field_x_mm = 0.0f;       ///< centre, field frame (mm)
  float field_y_mm = 0.0f;       ///< centre, field frame (mm)
  float height_mm = 0.0f;        ///< highest point above the floor (mm)
  float radius_mm = 0.0f;        ///< fitted socket radius (mm); 0 when no fit was possible
  float fit_rms_mm = 0.0f;       ///< RMS geometric residual of the circle fit (mm)
  std::uint32_t fit_points = 0;  ///< socket-slice vertices used by the fit
  std::uint32_t pixels = 0;      ///< pixels in the cluster
  float range_mm = 0.0f;         ///< horizontal distance robot origin -> centre (mm)
  float bearing_deg = 0.0f;      ///< direction of the centre, counter-clockwise from robot +x (degrees)
  float nearest_x_mm = 0.0f;     ///< nearest cluster point to the robot, robot frame (mm)
  float nearest_y_mm = 0.0f;     ///< nearest cluster point to the robot, robot frame (mm)
  float width_mm = 0.0f;         ///< footprint bounding box extent across the line of sight (mm)
  float median_x_mm = 0.0f;      ///< a robot's top-view median: of its points' x, robot frame (mm)
  float median_y_mm = 0.0f;      ///< ... and of their y (mm)
  float trimmed_x_mm = 0.0f;     ///< a robot's mean of its points inside both inter-quartile ranges (mm)
  float trimmed_y_mm = 0.0f;     ///< (mm)
  float top_x_mm = 0.0f;         ///< a robot's top (its points within 60 mm of its highest), middle (mm)
  float top_y_mm = 0.0f;         ///< (mm)
  std::uint8_t track_id = 0;     ///< a robot's track (1-255; 0: not tracked)
  float track_x_mm = 0.0f;  ///< its track's filtered centre, in the frame of x_mm (field with a pose) (mm)
  float track_y_mm = 0.0f;  ///< (mm)
  std::uint32_t track_age = 0;  ///< frames since its track began (frames)
  float vx_mm_s = 0.0f;         ///< its velocity, in the frame of x_mm / y_mm (field with a pose) (mm/s)
  float vy_mm_s = 0.0f;         ///< (mm/s)
};

/// Why a frame's heights come from the configured mount instead of a fitted floor.
enum class FloorFallback : std::uint8_t {
  kNone = 0,        ///< the floor was fitted
  kDisabled,        ///< floor.enabled is false
  kTooLittleFloor,  ///< fewer floor samples than floor.min_points
  kDegenerate,      ///< the samples do not span a plane
  kConcentrated,    ///< the samples are too close together to fix the slope
  kTiltedTooFar,    ///< the fitted plane is tilted beyond floor.max_tilt_deg
  kOffsetTooFar,    ///< the fitted plane is beyond floor.max_offset_mm
};

/// The text of a fallback, as the JSON Lines and the log give it.
std::string_view fallback_text(FloorFallback f);

/// The floor plane used for heights: h = (z - a x - b y - c) / sqrt(1 + a^2 + b^2), robot frame.
struct FloorPlane {
  float a = 0.0f;                                 ///< dz/dx (unitless)
  float b = 0.0f;                                 ///< dz/dy (unitless)
  float c_mm = 0.0f;                              ///< z at the robot origin (mm)
  bool fitted = false;                            ///< true: fitted to this frame; false: the configured mount
  std::uint32_t points = 0;                       ///< inliers of the fit
  float rms_mm = 0.0f;                            ///< RMS residual of the inliers (mm)
  FloorFallback fallback = FloorFallback::kNone;  ///< why the configured mount was used
};

}  // namespace kp
