// A station's view for the simulator: a Kinect on a tripod beside the field, and the landmarks it sees.
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "kp/scene_render.hpp"

namespace kp {

/// A landmark of the simulated field: its exact pixel and its field position (mm).
struct SimLandmark {
  double u_px = 0.0, v_px = 0.0;
  double x_mm = 0.0, y_mm = 0.0, z_mm = 0.0;
};

/// A Kinect 1.5 m up outside the field corner at (0, 0), looking across the field at 30 degrees down (yaw
/// 36 degrees), two robots on the field, the border walls, the Kinect v1's noise.
Scene station_scene();

/// The camera -> field transform of a scene's sensor (field = R camera + t): its mount on the robot, the
/// robot on the field.
void scene_camera_to_field(const Scene& s, Eigen::Matrix3d& r, Eigen::Vector3d& t);

/// The corners of the field's 350 mm squares in view of the scene's sensor (20 px from the edges, under
/// 3.5 m), clear of the robots by 350 mm and not hidden (a noise-free frame reads their depth within 1 %),
/// at their exact pixels.
std::vector<SimLandmark> station_landmarks(const Scene& s);

}  // namespace kp
