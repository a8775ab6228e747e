// A ray-casting renderer of Kinect v1 depth frames of a Eurobot field, for tests, the demo and the bench.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "kp/depth_model.hpp"
#include "kp/mount.hpp"
#include "kp/types.hpp"

namespace kp {

/// A vertical cylinder, field frame (mm).
struct SceneCylinder {
  float x_mm, y_mm, radius_mm, z0_mm, z1_mm;
};

/// A box rotated about z, field frame (mm, rad).
struct SceneBox {
  float x_mm, y_mm, half_x_mm, half_y_mm, z0_mm, z1_mm, yaw_rad;
};

/// What is really on the field, for scoring.
struct TrueObject {
  ElementClass cls;
  float x_mm, y_mm;  ///< field frame centre (mm)
  float height_mm;   ///< top (mm)
};

/// A scene: what stands on the field, where the robot and its sensor really are, and the sensor's flaws.
struct Scene {
  std::vector<SceneCylinder> cylinders;
  std::vector<SceneBox> boxes;
  std::vector<TrueObject> truth;
  Pose2D pose;                   ///< true robot pose
  MountConfig mount;             ///< true sensor mount
  DeviceConstants device;        ///< true sensor constants
  double noise_sigma_raw = 0.0;  ///< Gaussian disparity noise (raw units)
  int dead_columns = 8;          ///< right-hand columns that never return data (px)
};

/// Adds an element's cylinders; a king is a pawn base, a 40 mm radius figure and a 60 mm radius head.
void add_element(Scene& s, ElementClass c, float x_mm, float y_mm);
/// Adds an enemy robot body (box) with a beacon mast on top.
void add_robot(Scene& s, float x_mm, float y_mm, float yaw_rad, float size_x_mm, float size_y_mm,
               float height_mm);
/// Adds the 70 mm high, 22 mm thick border walls around a 3000 x 2100 field.
void add_border_walls(Scene& s, float length_mm = 3000.0f, float width_mm = 2100.0f);

/// Renders one raw 11-bit frame (640 x 480) by ray casting; noise drawn from rng.
void render_depth(const Scene& s, std::uint16_t* out, std::mt19937& rng);

/// The demo scene set: a paper-like constellation seen from the robot's start side.
Scene demo_scene(int variant);

}  // namespace kp
