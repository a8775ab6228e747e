// The station bench set: a Kinect beside the field watching two to four robots drive, with people around.
#pragma once

#include <random>

#include "kp/scene_sets.hpp"

namespace kp {

/// A station's scene: the Kinect 1-2.5 m up, 200-600 mm outside a field corner or the middle of a side,
/// looking at the field's middle (yaw +-5 degrees, pitch +-3 degrees off it, roll +-1 degree); the border
/// walls; two or three people standing 150-700 mm outside the border in view and, in every third
/// constellation, a referee standing 100-300 mm inside it (people: class robot, debris "person").
Scene station_robots_scene(int k, std::mt19937& rng);

/// Its 90 frames: `robots` enemy robots (random shapes and sizes) drive random paths (stops, straight runs,
/// arcs, 0.3-1 m/s) that keep them on the field, apart, clear of the people and within 3.7 m of the camera
/// (its depth limit is 4 m). The station stands still. Each frame's truth has every robot's position,
/// velocity and visible share (as this frame's render sees it: 0 out of view).
void add_station_frames(SimScene& sim, int robots, std::mt19937& rng);

}  // namespace kp
