// Ground truth as plain records: the objects on the field and the robot's poses, read from truth.toml.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "kp/types.hpp"

namespace kp {

/// Objects on the field that are no game element and no robot (the `debris` bench set).
enum class Debris : std::uint8_t {
  kNone = 0,    ///< a game element or a robot
  kBox = 1,     ///< a box, 100-400 mm across, 40-200 mm high
  kBag = 2,     ///< an irregular low heap
  kFigure = 3,  ///< a king's figure lying on its side
  kPerson = 4,  ///< a person beside the field (the station's scenes): never a robot
};
inline constexpr int kDebrisKinds = 5;

/// The truth file's name of a kind ("box", ...; "" for none).
std::string_view debris_name(Debris d);

/// What is really on the field, for scoring.
struct TrueObject {
  ElementClass cls;
  float x_mm, y_mm;               ///< field frame centre (mm)
  float height_mm;                ///< top (mm)
  float visible = 1.0f;           ///< share of its pixels in view, against it alone on the field
  Debris debris = Debris::kNone;  ///< debris: must not become an element (cls is kRobot)
  float reach_mm = 0.0f;          ///< debris: centre to its farthest point on the floor (mm)
};

/// Where a moving object (an enemy robot) is in one frame, and how fast it goes.
struct MovingTruth {
  int index = 0;         ///< its TrueObject (Truth::objects / Scene::truth)
  float x_mm = 0.0f;     ///< centre, field frame (mm)
  float y_mm = 0.0f;     ///< centre, field frame (mm)
  float yaw_rad = 0.0f;  ///< heading, counter-clockwise from field +x (rad)
  float vx_mm_s = 0.0f;  ///< velocity, field frame (mm/s)
  float vy_mm_s = 0.0f;  ///< velocity, field frame (mm/s)
  float visible = 1.0f;  ///< share of its pixels in view in this frame, against it alone on the field
};

/// The robot's state in one frame of a moving constellation.
struct FrameState {
  Pose2D true_pose;                  ///< where the robot is
  Pose2D reported_pose;              ///< what odometry says
  double pitch_deg;                  ///< the sensor's true pitch in this frame (bouncing)
  double bounce_g = 0.0;             ///< the bounce's own vertical acceleration (g)
  std::vector<MovingTruth> objects;  ///< the objects that move, where they are in this frame
};

/// A ground-truth file as read back.
struct Truth {
  std::string set;
  Pose2D true_pose, reported_pose;
  std::vector<TrueObject> objects;
  std::vector<FrameState> frames;  ///< empty: the poses above hold for every frame
};

/// Reads a ground-truth file.
bool read_truth(const std::string& path, Truth& out, std::string& error);

}  // namespace kp
