// The pictures of one processed frame: the depth, the mask, the clusters, the detections' outlines and labels
// in the image, and a top-down map of the field with our robot, its view and the detections.
#pragma once

#include <Eigen/Dense>
#include <optional>
#include <string_view>

#include "kp/picture.hpp"
#include "kp/pipeline.hpp"

namespace kp {

/// Each class's colour on every picture, and its label ("P", "PP", "K", "KP", "KPP", "R").
Rgb class_colour(ElementClass c);
std::string_view class_label(ElementClass c);
/// The colour of pixels without depth on the depth picture.
inline constexpr Rgb kHoleColour{255, 0, 255};

/// The raw depth in a colour map (near red, far blue), holes (2047, or outside the model's range) magenta.
void draw_depth(const std::uint16_t* raw, const DepthModel& model, RgbImage& out);
/// The mask: kept points white on black.
void draw_mask(const Pipeline& p, RgbImage& out);
/// Every cluster's runs in a colour of its own (clusters beyond the label limit grey), on black.
void draw_clusters(const Pipeline& p, RgbImage& out);

/// Where a robot-frame point (mm) appears in the frame's image (px), with the mount and the frame's attitude;
/// none behind the camera.
std::optional<Eigen::Vector2d> project_to_image(const Pipeline& p, const FrameResult& r,
                                                const Eigen::Vector3d& q);
/// The depth in grey with each detection's outline (the box around its cylinder's projection: radius 100 mm,
/// or half its width for a robot; from the floor to its height) and its label, in its class's colour.
void draw_detections(const std::uint16_t* raw, const Pipeline& p, const FrameResult& r, RgbImage& out);

/// The field from above (5 mm a pixel, 200 mm of margin): its 350 mm squares, the start areas and the border
/// walls, our robot with its heading and its view (28.5 degrees each side, 3.5 m), and each detection as a
/// disc in its class's colour with its label. Without a pose the robot frame is drawn, the robot at (0,
/// 1050).
void draw_field_map(const Pipeline& p, const FrameResult& r, RgbImage& out);
/// The map's pixel of a field point (mm).
void field_to_map(double x_mm, double y_mm, double& px, double& py);

}  // namespace kp
