// `replay --report DIR`: what the firmware saw, frame by frame, as PNG pictures and an index.html that ties
// them together with the detections (usable offline: no scripts, no outside files).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "kp/picture.hpp"
#include "kp/pipeline.hpp"

namespace kp {

/// Writes the pictures of every Nth frame and the page.
class ReportWriter {
 public:
  /// Creates dir (or uses it if it exists); every: the frames pictured are 0, every, 2 every, ...
  bool open(const std::string& dir, int every, std::string& error);
  /// The pictures of frame `index` (skipped unless a multiple of every): frame-NNNNN-depth.png, -mask,
  /// -clusters, -detections and -map; false with a message if one cannot be written.
  bool frame(std::uint32_t index, const std::uint16_t* raw, const Pipeline& p, const FrameResult& r,
             std::string& error);
  /// Writes index.html; false with a message.
  bool close(const std::string& title, std::string& error);

  static constexpr const char* kKinds[] = {"depth", "mask", "clusters", "detections", "map"};

 private:
  std::string dir_;
  int every_ = 1;
  std::string rows_;  ///< the page's rows, one per pictured frame
  std::uint32_t pictured_ = 0;
  RgbImage image_;
};

}  // namespace kp
