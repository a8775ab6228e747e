// The paper's pipeline wired stage after stage: depth -> vertices -> floor -> mask -> labels -> detections.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "kp/attitude.hpp"
#include "kp/classifier.hpp"
#include "kp/depth_model.hpp"
#include "kp/field_filter.hpp"
#include "kp/floor_fit.hpp"
#include "kp/labeling.hpp"
#include "kp/mount.hpp"
#include "kp/tracker.hpp"

namespace kp {

/// Every parameter of the paper's stages (the firmware's Config adds the CAN and run sections).
struct PipelineConfig {
  DeviceConstants device;
  MountConfig mount;
  AttitudeConfig attitude;
  FloorConfig floor;
  FieldFilterConfig field;
  LabelConfig label;
  ClassifyConfig classify;
  TrackConfig track;
};

/// Time spent per stage in one frame (us).
struct StageTimes {
  std::uint32_t floor_us = 0;     ///< floor plane fit
  std::uint32_t filter_us = 0;    ///< conversion, validity test, mask
  std::uint32_t label_us = 0;     ///< RLE + union-find + stacked joins
  std::uint32_t classify_us = 0;  ///< slice gathering, circle fits, classes
  std::uint32_t total_us = 0;     ///< whole frame
};

/// Everything the pipeline found in one frame.
struct FrameResult {
  std::uint32_t device_timestamp = 0;  ///< Kinect timestamp of the frame (60 MHz ticks)
  std::optional<Pose2D> pose;          ///< pose used for the field filter, if any
  AttitudeEstimate attitude;           ///< the pitch and roll this frame was seen with
  std::array<Detection, kMaxDetections> detections{};
  std::size_t count = 0;  ///< valid entries of detections
  FloorPlane floor;
  FilterStats filter;
  ClassifyStats classify;
  std::uint32_t stacked_joins = 0;  ///< stacked parts joined into one cluster
  bool label_overflow = false;      ///< more clusters than label.max_clusters
  StageTimes timing;
  std::span<const Detection> view() const { return {detections.data(), count}; }
};

/// Owns every per-frame buffer (sized once here); process() does not allocate.
class Pipeline {
 public:
  explicit Pipeline(const PipelineConfig& cfg);

  /// Runs all stages on one 640x480 raw frame, with the accelerometer sample taken with it, if any.
  const FrameResult& process(const std::uint16_t* raw, std::uint32_t device_timestamp,
                             const std::optional<Pose2D>& pose, const std::optional<AccelG>& accel = {});
  /// Forgets the attitude of earlier frames (a new recording or a reopened device).
  void restart() {
    attitude_.reset();
    tracker_.reset();
  }

  const PipelineConfig& config() const { return cfg_; }
  /// The robot's colour from the team switch (0 red, 1 blue, -1 unknown): which start-area boxes of the
  /// static map apply from the next frame on.
  void set_team(int team) { cfg_.field.team = team; }
  const DepthModel& model() const { return model_; }
  const RobotRays& rays() const { return rays_; }
  /// The last frame's mask as bytes 0 / 1, made from the row bitsets on the first call after a frame (the
  /// frame itself only needs the bits).
  const std::uint8_t* mask() const;
  const MaskRow* mask_bits() const { return bits_.data(); }
  const VertexImage& vertices() const { return vertices_; }
  const Labeler& labeler() const { return labeler_; }
  const Classifier& classifier() const { return classifier_; }
  const Tracker& tracker() const { return tracker_; }

 private:
  void aim(const Attitude& a);
  void fit_floor(const std::uint16_t* raw, FrameResult& r);

  PipelineConfig cfg_;
  DepthModel model_;
  RobotRays rays_;
  AttitudeFilter attitude_;
  Attitude aimed_;  ///< the attitude rays_ is aimed with
  FloorFitter floor_;
  Labeler labeler_;
  Classifier classifier_;
  Tracker tracker_;
  mutable std::vector<std::uint8_t> mask_;  ///< mask(): bytes of bits_
  mutable bool mask_current_ = false;       ///< mask_ holds the last frame's bits_
  std::vector<MaskRow> bits_;               ///< the mask as row bitsets
  VertexImage vertices_;
  FrameResult result_;
};

}  // namespace kp
