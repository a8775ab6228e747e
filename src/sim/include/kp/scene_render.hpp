// A ray-casting renderer of Kinect v1 depth frames of a Eurobot field, for tests, the demo and the bench.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "kp/depth_model.hpp"
#include "kp/mount.hpp"
#include "kp/truth.hpp"
#include "kp/types.hpp"

namespace kp {

/// A vertical cylinder, field frame (mm).
struct SceneCylinder {
  float x_mm, y_mm, radius_mm, z0_mm, z1_mm;
  int truth = -1;  ///< index of the TrueObject it belongs to (-1: fixed field parts)
};

/// A box rotated about z, field frame (mm, rad).
struct SceneBox {
  float x_mm, y_mm, half_x_mm, half_y_mm, z0_mm, z1_mm, yaw_rad;
  int truth = -1;  ///< index of the TrueObject it belongs to (-1: fixed field parts)
};

/// Sensor effects beyond independent noise; each one off by default so a bench can switch them one by one.
struct SensorEffects {
  bool shadows = false;               ///< IR shadows: points the projector cannot see read 2047
  double projector_offset_mm = 75.0;  ///< projector beside the camera, along camera +X (mm)
  double noise_sigma_per_m = 0.0;     ///< extra white noise per metre of depth (raw units / m)
  double correlated_sigma_raw = 0.0;  ///< spatially correlated noise, per scale (raw units)
  int correlated_scale_px = 0;        ///< finest correlation scale; 4x and 16x it are added too (px; 0 = off)
  double dropout = 0.0;               ///< probability that a pixel reads 2047 anyway
  double edge_drop = 0.0;             ///< at a depth edge: probability the farther pixel reads 2047
  double edge_fatten = 0.0;           ///< ... or takes the nearer pixel's depth (foreground fattening)
  double edge_jump = 0.04;            ///< a depth edge: neighbours differ by more than this fraction of depth
  double corner_distortion_raw =
      0.0;  ///< smooth radial error reaching this at the image corners (raw; + = farther)
};

/// A scene: what stands on the field, where the robot and its sensor really are, and the sensor's flaws.
struct Scene {
  std::vector<SceneCylinder> cylinders;
  std::vector<SceneBox> boxes;
  std::vector<TrueObject> truth;
  Pose2D pose;                   ///< true robot pose
  MountConfig mount;             ///< true sensor mount
  DeviceConstants device;        ///< true sensor constants
  double noise_sigma_raw = 0.0;  ///< Gaussian disparity noise, independent per pixel (raw units)
  int dead_columns = 8;          ///< right-hand columns that never return data (px)
  SensorEffects effects;         ///< what else makes a real Kinect hard
};

/// The sensor model measured against real frames (see the realism test): independent and correlated disparity
/// noise growing with range, rare dropouts, IR shadows, ragged edges.
SensorEffects kinect_v1_effects();
/// The independent noise that goes with it (raw units).
inline constexpr double kKinectV1SigmaRaw = 0.45;

/// The figure on a king's (or queen's) base: the rules do not fix it, so several plausible ones.
enum class Figure {
  kColumn,     ///< 40 mm radius column and a 60 mm radius head, top 250 mm above its base's floor
  kChessKing,  ///< tapered chess king with a collar and a cross, top 270 mm
  kQueen,      ///< slim waist, wide crown and a knob, top 245 mm
  kBlock,      ///< a 120 x 120 mm block (cardboard figure), top 230 mm
  kPlate,      ///< a 160 x 20 mm cut-out board, top 260 mm
};
inline constexpr int kFigureCount = 5;
/// Top of a figure above its own pawn base's floor (mm).
float figure_top_mm(Figure f);

/// Adds an element's primitives; a king is a pawn base with a figure (default: the column).
void add_element(Scene& s, ElementClass c, float x_mm, float y_mm, Figure figure = Figure::kColumn,
                 float figure_yaw_rad = 0.0f);

/// An enemy robot's body; all carry a 40 mm radius, 80 mm beacon mast on top.
enum class RobotShape {
  kBox,       ///< size_x by size_y
  kCylinder,  ///< diameter size_x
  kRounded,   ///< size_x by size_y with corners rounded to a 50 mm radius
  kSkirted,   ///< a size_x by size_y base to 120 mm and a narrower upper body with an arm sticking out
};
inline constexpr int kRobotShapeCount = 4;
/// An enemy robot's body: where it stands, how it is turned, its size and shape.
struct RobotBody {
  float x_mm, y_mm;            ///< centre, field frame (mm)
  float yaw_rad;               ///< counter-clockwise from field +x (rad)
  float size_x_mm, size_y_mm;  ///< footprint (mm; a cylinder's diameter is size_x)
  float height_mm;             ///< body height, the mast not included (mm)
  RobotShape shape = RobotShape::kBox;
};

/// Adds an enemy robot with a beacon mast on top.
void add_robot(Scene& s, const RobotBody& r);
/// Moves every primitive of true object `index`: turned by dyaw_rad about its centre, then shifted by
/// (dx_mm, dy_mm); its truth centre moves with it.
void move_object(Scene& s, int index, float dx_mm, float dy_mm, float dyaw_rad);
/// Adds the 70 mm high, 22 mm thick border walls around a 3000 x 2100 field.
void add_border_walls(Scene& s, float length_mm = 3000.0f, float width_mm = 2100.0f);

/// Renders one raw 11-bit frame (640 x 480) by ray casting; noise drawn from rng. With ids, also the truth
/// index of what each pixel sees (-1: floor, field parts, or nothing: the projector's shadow).
void render_depth(const Scene& s, std::uint16_t* out, std::mt19937& rng, std::vector<int>* ids = nullptr);

/// Sets every TrueObject's visible share: its pixels in the scene (hidden by nothing, and out of the IR
/// projector's shadow if the scene has shadows) over its pixels with nothing else there; with only, just
/// those objects' (by truth index).
void compute_visibility(Scene& s, const std::vector<int>& only = {});

/// The demo scene set: a paper-like constellation seen from the robot's start side.
Scene demo_scene(int variant);

}  // namespace kp
