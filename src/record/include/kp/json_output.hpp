// JSON Lines output of one frame's detections (the replay contract).
#pragma once

#include <fmt/format.h>

#include <cstdint>
#include <span>
#include <string_view>

#include "kp/pipeline.hpp"

namespace kp {

/// Appends one JSON object (no newline) for a processed frame.
void append_frame_json(fmt::memory_buffer& out, std::uint32_t frame_index, const FrameResult& r);

/// Appends `, "clusters_debug": [...]`: every cluster of at least min_pixels with the classifier's verdict.
void append_verdicts_json(fmt::memory_buffer& out, std::span<const ClusterVerdict> verdicts);

/// Appends the JSON object of a frame that could not be read.
void append_error_json(fmt::memory_buffer& out, std::uint32_t frame_index, std::uint32_t device_timestamp,
                       std::string_view error);

}  // namespace kp
