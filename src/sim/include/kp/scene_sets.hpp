// Named sets of simulated scenes (the paper's three tests and harder ones) and their ground-truth files.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "kp/scene_render.hpp"
#include "kp/truth.hpp"

namespace kp {

/// One simulated constellation: the scene and the pose the firmware is told (odometry-like error).
/// A robot driving on an arc at constant speed and turn rate, from a start pose at time 0.
struct Arc {
  Pose2D start;             ///< field frame
  double speed_mm_s = 0.0;  ///< forward speed (mm/s)
  double turn_rad_s = 0.0;  ///< counter-clockwise turn rate (rad/s)
  /// The pose t_s seconds after the start.
  Pose2D at(double t_s) const;
};

struct SimScene {
  Scene scene;
  Pose2D reported_pose;             ///< what the firmware gets (field frame)
  std::vector<FrameState> frames;   ///< per frame, for a moving robot (empty: standing still)
  double accel_noise_counts = 8.0;  ///< accelerometer noise (counts, 819 per g)
  /// A robot on an arc (the turning set): frame f is exposed at f / 30 s, arrives arrival_lag_s later (the
  /// dump's host time, as a recorder stamps it), and its poses go out on the bus at 100 Hz (poses.can).
  std::optional<Arc> arc;
  double arrival_lag_s = 0.0;  ///< exposure to arrival (s)
};

/// Elements placed in front of a robot at (150, 1050) looking along +x, between min and max range, inside the
/// field and not hidden behind one another (a low element may stand in front of a far one). With
/// vary_figures, each king gets one of the figure shapes at random (the placement does not change).
Scene place_elements(const std::vector<ElementClass>& classes, unsigned seed, float min_range_mm = 700.0f,
                     float max_range_mm = 2800.0f, bool allow_hidden = false, bool vary_figures = false);

/// How strongly each effect is applied to a set's constellations: 1 is the expected size (below), 0 is off,
/// 2 is twice as large. The sweep (scripts/bench-sweep) varies one at a time.
struct EffectLevels {
  double noise = 1.0;   ///< the measured sensor model: every noise sigma, dropouts, ragged edges (x level);
                        ///< IR shadows on when > 0
  double device = 1.0;  ///< per-device calibration error: disparity offset uniform +-1.5 raw, scale +-1 %,
                        ///< focal length +-0.5 %, principal point +-4 px, corners 0-3 raw farther
  double mount = 1.0;   ///< mount error: pitch and roll sigma 0.25 degree, height sigma 3 mm
  double jitter = 1.0;  ///< moving set: bounce amplitude 0.6 degree, pitch jitter sigma 0.1 degree, the
                        ///< bounce's acceleration 0.05 g and accelerometer noise 8 counts
  double pose = 1.0;    ///< pose handed to the firmware: sigma 15 mm and 0.5 degree; odometry drift 1 mm
                        ///< per frame and 1 % scale while moving
};

/// An enemy robot of the k-th shape (cycling through them) and a random size: 220-350 mm across (a cylinder
/// at least 300), body 250-350 mm high; at the origin, yaw 0.
RobotBody random_robot_body(int k, std::mt19937& rng);
/// How far a robot body reaches from its centre on the floor (mm).
float robot_reach_mm(const RobotBody& b);

/// Parses "noise=1,device=0.5,..." (any subset, or "off" for all 0); false with a message on a bad list.
bool parse_effect_levels(const std::string& text, EffectLevels& out, std::string& error);

/// The names simulate --scene-set accepts.
std::vector<std::string> scene_set_names();

/// Builds a set's constellations (effects on: the measured Kinect model, mount and pose errors);
/// false for an unknown name.
bool make_scene_set(const std::string& name, unsigned seed, int constellations, std::vector<SimScene>& out,
                    const EffectLevels& levels = {});

/// The calibration constellation of a set's constellation: the same sensor (device, mount, effects) in the
/// robot's usual start pose, 12 pawns at known spots 0.65-2.8 m ahead, none hidden; the reported pose is the
/// true one off by what placing the robot by hand gives (sigma 2 mm, 0.15 degree).
SimScene calibration_scene(const SimScene& like, unsigned seed);

/// The ground-truth file of a constellation (TOML).
std::string truth_toml(const SimScene& s, const std::string& set_name);

}  // namespace kp
