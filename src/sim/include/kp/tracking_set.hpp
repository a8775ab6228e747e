// The tracking bench set: enemy robots driving paths (stops, straight runs, arcs, up to 1 m/s) in front of
// our moving robot, with each frame's true positions and velocities.
#pragma once

#include <random>
#include <vector>

#include "kp/scene_sets.hpp"
#include "kp/types.hpp"

namespace kp {

/// A piece of an enemy's path: until end_s it approaches speed_mm_s at the path's acceleration and turns at
/// turn_rad_s (a robot that turns while stopped turns in place).
struct PathSegment {
  double end_s = 0.0;       ///< when the segment ends, from the path's start (s)
  double speed_mm_s = 0.0;  ///< the speed it drives towards (mm/s)
  double turn_rad_s = 0.0;  ///< counter-clockwise turn rate (rad/s)
};

/// An enemy robot's path: a start pose, an acceleration limit and its segments.
struct EnemyPath {
  Pose2D start;                       ///< field frame at time 0
  double accel_mm_s2 = 2000.0;        ///< how fast its speed changes (mm/s^2)
  std::vector<PathSegment> segments;  ///< in time order; after the last one it stops
};

/// Where a path is at one time and how fast it goes there.
struct PathSample {
  Pose2D pose;           ///< field frame
  float vx_mm_s = 0.0f;  ///< field frame (mm/s)
  float vy_mm_s = 0.0f;  ///< field frame (mm/s)
};

/// The path integrated in 1 ms steps and sampled at f * frame_s for f < frames.
std::vector<PathSample> sample_path(const EnemyPath& path, int frames, double frame_s);

/// A random path from start lasting duration_s: a stop of 0.4-1 s, then straight runs, arcs (radius at least
/// 250 mm) and stops, at 0.3-1 m/s with an acceleration of 1.5-3 m/s^2.
EnemyPath random_path(const Pose2D& start, double duration_s, std::mt19937& rng);

/// The tracking set's frames: our robot drives a gentle arc at 200 mm/s with a bouncing mount and odometry
/// error (as the moving set), and `robots` enemy robots (random shapes and sizes) drive random paths that
/// keep them in the field, in view (26 degrees of the axis, 0.8-3.3 m) and apart, for 90 frames. Each
/// frame's truth has every robot's position, velocity and visible share (rendered when two robots are
/// within a few degrees of each other as seen from the sensor).
void add_tracking_frames(SimScene& sim, int robots, const EffectLevels& levels, std::mt19937& rng);

/// The scene of frame f of a constellation: the robot's true pose and pitch in that frame, and every moving
/// object where it is then.
Scene scene_at_frame(const SimScene& sim, std::size_t f);

}  // namespace kp
