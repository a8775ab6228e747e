// One-to-one matching of detections to true objects, nearest pairs first (the paper: an element is detected
// or not).
#include "kp/scoring.hpp"

#include <algorithm>
#include <cmath>
#include <tuple>

namespace kp {

FrameScore score_frame(std::span<const Detection> det, std::span<const TrueObject> truth, float radius) {
  FrameScore s;
  s.truths = static_cast<std::uint32_t>(truth.size());
  s.match_of_truth.assign(truth.size(), -1);
  std::vector<std::tuple<float, std::size_t, std::size_t>> pairs;
  for (std::size_t t = 0; t < truth.size(); ++t) {
    for (std::size_t d = 0; d < det.size(); ++d) {
      if (!det[d].has_field) continue;
      const float e = std::hypot(det[d].field_x_mm - truth[t].x_mm, det[d].field_y_mm - truth[t].y_mm);
      if (e <= radius) pairs.emplace_back(e, t, d);
    }
  }
  std::sort(pairs.begin(), pairs.end());
  std::vector<bool> used(det.size(), false);
  for (const auto& [e, t, d] : pairs) {
    if (s.match_of_truth[t] >= 0 || used[d]) continue;
    s.match_of_truth[t] = static_cast<int>(d);
    used[d] = true;
    ++s.matched;
    if (det[d].cls == truth[t].cls) ++s.class_correct;
    s.position_errors_mm.push_back(e);
  }
  for (bool u : used) s.false_positives += u ? 0 : 1;
  return s;
}

}  // namespace kp
