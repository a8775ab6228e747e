// Scoring of detections against ground truth as in the paper's tables: one-to-one matches within 80 mm.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "kp/truth.hpp"
#include "kp/types.hpp"

namespace kp {

/// The outcome of matching one frame.
struct FrameScore {
  std::uint32_t truths = 0;               ///< true objects expected
  std::uint32_t matched = 0;              ///< true objects with a detection within the radius
  std::uint32_t class_correct = 0;        ///< ... of the right class
  std::uint32_t false_positives = 0;      ///< detections matching nothing
  std::vector<float> position_errors_mm;  ///< per match, field frame
  std::vector<int> match_of_truth;        ///< detection index per truth, -1 if missed
};

/// Greedy nearest-first one-to-one matching in the field frame (detections need has_field).
FrameScore score_frame(std::span<const Detection> detections, std::span<const TrueObject> truth,
                       float match_radius_mm = 80.0f);

}  // namespace kp
