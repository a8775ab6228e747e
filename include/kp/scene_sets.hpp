// Named sets of simulated scenes (the paper's three tests and harder ones) and their ground-truth files.
#pragma once

#include <string>
#include <vector>

#include "kp/scene_render.hpp"

namespace kp {

/// One simulated constellation: the scene and the pose the firmware is told (odometry-like error).
struct SimScene {
  Scene scene;
  Pose2D reported_pose;  ///< what the firmware gets (field frame)
};

/// Elements placed in front of a robot at (150, 1050) looking along +x, between min and max range, inside the
/// field and not hidden behind one another (a low element may stand in front of a far one).
Scene place_elements(const std::vector<ElementClass>& classes, unsigned seed, float min_range_mm = 700.0f,
                     float max_range_mm = 2800.0f);

/// The names simulate --scene-set accepts.
std::vector<std::string> scene_set_names();

/// Builds a set's constellations (effects on: the measured Kinect model, mount and pose errors);
/// false for an unknown name.
bool make_scene_set(const std::string& name, unsigned seed, int constellations, std::vector<SimScene>& out);

/// The ground-truth file of a constellation (TOML).
std::string truth_toml(const SimScene& s, const std::string& set_name);

/// Reads a ground-truth file: the reported pose and the true objects (field frame).
bool read_truth(const std::string& path, Pose2D& reported, std::vector<TrueObject>& objects,
                std::string& set_name, std::string& error);

}  // namespace kp
