// Named sets of simulated scenes (the paper's three tests and harder ones) and their ground-truth files.
#pragma once

#include <string>
#include <vector>

#include "kp/scene_render.hpp"

namespace kp {

/// The robot's state in one frame of a moving constellation.
struct FrameState {
  Pose2D true_pose;      ///< where the robot is
  Pose2D reported_pose;  ///< what odometry says
  double pitch_deg;      ///< the sensor's true pitch in this frame (bouncing)
};

/// One simulated constellation: the scene and the pose the firmware is told (odometry-like error).
struct SimScene {
  Scene scene;
  Pose2D reported_pose;            ///< what the firmware gets (field frame)
  std::vector<FrameState> frames;  ///< per frame, for a moving robot (empty: standing still)
};

/// A ground-truth file as read back.
struct Truth {
  std::string set;
  Pose2D true_pose, reported_pose;
  std::vector<TrueObject> objects;
  std::vector<FrameState> frames;  ///< empty: the poses above hold for every frame
};

/// Elements placed in front of a robot at (150, 1050) looking along +x, between min and max range, inside the
/// field and not hidden behind one another (a low element may stand in front of a far one).
Scene place_elements(const std::vector<ElementClass>& classes, unsigned seed, float min_range_mm = 700.0f,
                     float max_range_mm = 2800.0f, bool allow_hidden = false);

/// The names simulate --scene-set accepts.
std::vector<std::string> scene_set_names();

/// Builds a set's constellations (effects on: the measured Kinect model, mount and pose errors);
/// false for an unknown name.
bool make_scene_set(const std::string& name, unsigned seed, int constellations, std::vector<SimScene>& out);

/// The ground-truth file of a constellation (TOML).
std::string truth_toml(const SimScene& s, const std::string& set_name);

/// Reads a ground-truth file.
bool read_truth(const std::string& path, Truth& out, std::string& error);

}  // namespace kp
