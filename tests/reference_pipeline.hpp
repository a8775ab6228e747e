// A straightforward reference of the pipeline's fast paths, written separately: one pixel at a time, no
// candidate pass, pixel-level union-find over 4-neighbours instead of runs, statistics per pixel.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "kp/config.hpp"
#include "kp/field_filter.hpp"
#include "kp/labeling.hpp"

namespace kp {

/// What the reference computes for one frame.
struct ReferenceFrame {
  std::vector<std::uint8_t> mask;  ///< 1 = kept pixel
  std::vector<Vertex> vertices;    ///< valid at mask pixels
  std::vector<int> label;          ///< cluster of each pixel after the stacking joins, -1 off the mask
  std::vector<Cluster> clusters;   ///< in order of their first pixel (raster order)
  std::vector<Run> runs;           ///< maximal same-cluster stretches of a row, for the classifier
  WallEstimate walls[kBorders];
};

/// The reference of filter_field + Labeler::label on the floor the pipeline fitted, with the rays aimed as
/// the pipeline aimed them. It shares only the model's equations with the fast paths: the depth table,
/// PixelGeometry::vertex and the 3D test's formula.
ReferenceFrame reference_frame(const std::uint16_t* raw, const Config& cfg, const FloorPlane& floor,
                               const std::optional<Pose2D>& pose, const Attitude& aimed);

}  // namespace kp
