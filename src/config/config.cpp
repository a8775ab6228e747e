// Config loading with toml++: unknown keys, wrong types and out-of-range values are errors naming the key.
#include "kp/config.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

namespace kp {

namespace {

using K = ParamSpec::Kind;

// The names of the choice keys' values, in the order of their enums.
constexpr std::string_view kFitMethods[] = {"algebraic", "geometric", "known_radius"};
constexpr std::string_view kTrackCentres[] = {"centroid",     "nearest_plus_half_width", "median",
                                              "trimmed_mean", "shifted_centroid",        "top"};
constexpr std::string_view kAttitudeModes[] = {"fused", "floor", "accel", "fixed"};

constexpr const char* kBoxKeys[6] = {"x_min_mm", "x_max_mm", "y_min_mm", "y_max_mm", "z_min_mm", "z_max_mm"};

// The boxes as an array of tables ([[name]]), written by toml++.
std::string box_list_toml(const std::vector<Box3>& boxes, const char* name) {
  if (boxes.empty()) return "";
  toml::array list;
  for (const Box3& b : boxes) {
    const float v[6] = {b.x_min, b.x_max, b.y_min, b.y_max, b.z_min, b.z_max};
    toml::table t;
    for (int k = 0; k < 6; ++k) t.insert(kBoxKeys[k], static_cast<double>(v[k]));
    if (b.team >= 0) t.insert("colour", b.team == 0 ? "red" : "blue");
    list.push_back(std::move(t));
  }
  std::ostringstream ss;
  ss << toml::toml_formatter{toml::table{{name, std::move(list)}},
                             toml::format_flags::relaxed_float_precision}
     << "\n\n";
  return ss.str();
}

// A static-map box's optional colour ("red", "blue": masked only for the robot of that team); -1 without.
bool box_team(const toml::table& t, const char* name, std::size_t i, std::int8_t& team, std::string& error) {
  const toml::node* n = t.get("colour");
  if (!n) return true;
  const auto v = n->value<std::string>();
  if (std::string_view(name) == "static_map" && v && (*v == "red" || *v == "blue")) {
    team = *v == "red" ? 0 : 1;
    return true;
  }
  error = std::string_view(name) == "static_map"
              ? fmt::format("config: {}[{}].colour must be \"red\" or \"blue\"", name, i)
              : fmt::format("config: unknown key {}[{}].colour", name, i);
  return false;
}

bool load_boxes(const toml::node& node, const char* name, std::vector<Box3>& out, std::string& error) {
  const toml::array* arr = node.as_array();
  if (!arr) {
    error = fmt::format("config: {} must be an array of tables ([[{}]])", name, name);
    return false;
  }
  if (arr->size() > kMaxBoxes) {
    error = fmt::format("config: {} has {} boxes, at most {} allowed", name, arr->size(), kMaxBoxes);
    return false;
  }
  out.clear();
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const toml::table* t = (*arr)[i].as_table();
    if (!t) {
      error = fmt::format("config: {}[{}] must be a table", name, i);
      return false;
    }
    float v[6];
    for (int k = 0; k < 6; ++k) {
      const toml::node* n = t->get(kBoxKeys[k]);
      if (!n || !(n->is_integer() || n->is_floating_point())) {
        error = fmt::format("config: {}[{}].{} missing or not a number (mm, -10000 to 10000)", name, i,
                            kBoxKeys[k]);
        return false;
      }
      const double d = n->value<double>().value_or(0.0);
      if (!(d >= -10000.0 && d <= 10000.0)) {
        error =
            fmt::format("config: {}[{}].{} = {} out of range [-10000, 10000] (mm)", name, i, kBoxKeys[k], d);
        return false;
      }
      v[k] = static_cast<float>(d);
    }
    std::int8_t team = -1;
    if (!box_team(*t, name, i, team, error)) return false;
    for (const auto& [key, val] : *t) {
      bool known = team >= 0 && key.str() == "colour";
      for (const char* bk : kBoxKeys) known = known || key.str() == bk;
      if (!known) {
        error = fmt::format("config: unknown key {}[{}].{}", name, i, key.str());
        return false;
      }
    }
    for (int k = 0; k < 6; k += 2) {
      if (v[k] > v[k + 1]) {
        error = fmt::format("config: {}[{}].{} ({}) must not exceed {} ({})", name, i, kBoxKeys[k], v[k],
                            kBoxKeys[k + 1], v[k + 1]);
        return false;
      }
    }
    out.push_back({v[0], v[1], v[2], v[3], v[4], v[5], team});
  }
  return true;
}

// The [device] keys.
void device_specs(Config& c, std::vector<ParamSpec>& out) {
  out.insert(
      out.end(),
      {
          {"device.depth_scale_cm", K::kDouble, &c.device.depth_scale_cm, 30000, 40000, "cm*raw",
           "depth D = depth_scale_cm / (depth_offset_raw - raw) cm (paper: 34400)"},
          {"device.depth_offset_raw", K::kDouble, &c.device.depth_offset_raw, 1000, 1200, "raw",
           "raw value of infinite depth (paper: 1090)"},
          {"device.focal_px", K::kDouble, &c.device.focal_px, 400, 700, "px", "focal length (paper: 560)"},
          {"device.cx_px", K::kDouble, &c.device.cx_px, 250, 390, "px",
           "principal point column (paper: 320)"},
          {"device.cy_px", K::kDouble, &c.device.cy_px, 170, 310, "px", "principal point row (paper: 240)"},
          {"device.mirrored", K::kBool, &c.device.mirrored, 0, 1, "-",
           "true if the driver delivers mirrored images (libfreenect v1 does not)"},
          {"device.min_depth_mm", K::kDouble, &c.device.min_depth_mm, 300, 2000, "mm",
           "nearer depths are invalid"},
          {"device.max_depth_mm", K::kDouble, &c.device.max_depth_mm, 1000, 10000, "mm",
           "farther depths are invalid"},
      });
}

// The [mount] keys.
void mount_specs(Config& c, std::vector<ParamSpec>& out) {
  out.insert(out.end(), {
                            {"mount.pitch_deg", K::kDouble, &c.mount.pitch_deg, -45, 90, "deg",
                             "tilt of the optical axis below horizontal (paper: 14.5)"},
                            {"mount.roll_deg", K::kDouble, &c.mount.roll_deg, -30, 30, "deg",
                             "roll about the optical axis, left side up"},
                            {"mount.yaw_deg", K::kDouble, &c.mount.yaw_deg, -180, 180, "deg",
                             "yaw, counter-clockwise from robot +x"},
                            {"mount.height_mm", K::kDouble, &c.mount.height_mm, 0, 2000, "mm",
                             "optical centre above the floor (paper: 255)"},
                            {"mount.forward_mm", K::kDouble, &c.mount.forward_mm, -1000, 1000, "mm",
                             "optical centre forward of the robot reference point"},
                            {"mount.lateral_mm", K::kDouble, &c.mount.lateral_mm, -1000, 1000, "mm",
                             "optical centre left of the robot reference point"},
                        });
}

// The [attitude] keys: the filter of the mount's pitch and roll over frames (docs/pipeline.md).
void attitude_specs(Config& c, std::vector<ParamSpec>& out) {
  AttitudeConfig& a = c.attitude;
  out.insert(
      out.end(),
      {
          {"attitude.mode", K::kChoice, &a.mode, 0, 3, "-",
           "what aims each frame: \"fused\" (accelerometer and floor fit), \"floor\", \"accel\" or "
           "\"fixed\" (the configured mount)",
           kAttitudeModes},
          {"attitude.accel_noise_deg", K::kDouble, &a.accel_noise_deg, 0.01, 20, "deg",
           "sigma of one accelerometer sample's pitch and roll, at least (the floor fits measure it)"},
          {"attitude.accel_noise_window", K::kDouble, &a.accel_noise_window, 1, 10000, "frames",
           "frames over which the samples' noise is measured against the floor fits"},
          {"attitude.accel_gate_sigma", K::kDouble, &a.accel_gate_sigma, 1, 100, "count",
           "a sample this many sigma off the prediction is not used"},
          {"attitude.accel_max_dev_g", K::kDouble, &a.accel_max_dev_g, 0.01, 1, "g",
           "a sample whose magnitude is this far from 1 g (a shock) is not used"},
          {"attitude.floor_noise_deg", K::kDouble, &a.floor_noise_deg, 0.01, 10, "deg",
           "sigma of one floor fit's pitch and roll"},
          {"attitude.angle_noise_deg", K::kDouble, &a.angle_noise_deg, 0, 10, "deg",
           "sigma of the mount's own random change of angle per frame"},
          {"attitude.accel_process_deg_s2", K::kDouble, &a.accel_process_deg_s2, 0, 100000, "deg/s^2",
           "sigma of the mount's angular acceleration (a 3 Hz bounce of 0.6 degree: 213)"},
          {"attitude.start_sigma_deg", K::kDouble, &a.start_sigma_deg, 0.01, 30, "deg",
           "sigma of the configured mount when the filter starts"},
          {"attitude.max_deviation_deg", K::kDouble, &a.max_deviation_deg, 0, 30, "deg",
           "the estimate stays this close to the configured mount"},
          {"attitude.aim_step_deg", K::kDouble, &a.aim_step_deg, 0, 10, "deg",
           "the rays are aimed anew when the estimate moves this far from their aim (the floor fit takes "
           "out less)"},
          {"attitude.refit_tilt_deg", K::kDouble, &a.refit_tilt_deg, 0.05, 20, "deg",
           "a floor fitted this tilted against the frame's aim is fitted again, aimed at it"},
          {"attitude.refits", K::kInt, &a.refits, 0, 5, "count",
           "at most this many such fits again per frame (0: the aim is never corrected)"},
          {"attitude.max_gap_s", K::kDouble, &a.max_gap_s, 0.05, 60, "s",
           "a longer gap between frames starts the filter again from the configured mount"},
      });
}

// The [floor] keys.
void floor_specs(Config& c, std::vector<ParamSpec>& out) {
  out.insert(out.end(), {
                            {"floor.enabled", K::kBool, &c.floor.enabled, 0, 1, "-",
                             "fit the floor plane in every frame (false: trust the configured mount)"},
                            {"floor.sample_step_px", K::kInt, &c.floor.sample_step_px, 1, 32, "px",
                             "sample every n-th row and column"},
                            {"floor.max_range_mm", K::kDouble, &c.floor.max_range_mm, 500, 10000, "mm",
                             "ignore farther floor samples"},
                            {"floor.search_band_mm", K::kDouble, &c.floor.search_band_mm, 5, 300, "mm",
                             "first pass takes samples this close to the configured floor"},
                            {"floor.final_band_mm", K::kDouble, &c.floor.final_band_mm, 2, 100, "mm",
                             "inlier band of the last pass"},
                            {"floor.iterations", K::kInt, &c.floor.iterations, 1, 20, "count",
                             "trimmed least-squares passes"},
                            {"floor.min_points", K::kInt, &c.floor.min_points, 10, 100000, "count",
                             "fewer inliers: use the configured mount and say so"},
                            {"floor.max_tilt_deg", K::kDouble, &c.floor.max_tilt_deg, 0, 20, "deg",
                             "largest accepted tilt of the fitted floor against the configured mount"},
                            {"floor.max_offset_mm", K::kDouble, &c.floor.max_offset_mm, 0, 500, "mm",
                             "largest accepted height offset of the fitted floor"},
                            {"floor.min_spread_mm", K::kDouble, &c.floor.min_spread_mm, 0, 5000, "mm",
                             "inliers must span this much in x and in y"},
                        });
}

// The [field] keys.
void field_specs(Config& c, std::vector<ParamSpec>& out) {
  out.insert(
      out.end(),
      {
          {"field.length_mm", K::kDouble, &c.field.field_length_mm, 500, 10000, "mm",
           "playing area along field x"},
          {"field.width_mm", K::kDouble, &c.field.field_width_mm, 500, 10000, "mm",
           "playing area along field y"},
          {"field.margin_mm", K::kDouble, &c.field.margin_mm, -500, 500, "mm",
           "drop points this close to the border (absorbs pose error; paper: 0)"},
          {"field.floor_margin_mm", K::kDouble, &c.field.floor_margin_mm, 0, 100, "mm",
           "keep points this far above the floor (paper: 0, which lets floor noise in)"},
          {"field.max_height_mm", K::kDouble, &c.field.max_height_mm, 50, 2000, "mm",
           "drop higher points (paper: 350; a king on two pawns is 350 high)"},
          {"field.no_pose_max_range_mm", K::kDouble, &c.field.no_pose_max_range_mm, 100, 10000, "mm",
           "without a pose keep points up to this far ahead"},
          {"field.no_pose_half_width_mm", K::kDouble, &c.field.no_pose_half_width_mm, 100, 10000, "mm",
           "without a pose keep points up to this far to either side"},
          {"field.static_map_inflate_mm", K::kDouble, &c.field.static_map_inflate_mm, 0, 500, "mm",
           "grow static-map boxes by this in x and y"},
          {"field.walls_enabled", K::kBool, &c.field.walls_enabled, 0, 1, "-",
           "with a pose, find each border wall's face and cut in front of it instead of using the margin"},
          {"field.wall_height_mm", K::kDouble, &c.field.wall_height_mm, 20, 500, "mm", "border wall height"},
          {"field.wall_search_mm", K::kDouble, &c.field.wall_search_mm, 10, 600, "mm",
           "look for a wall face within this of where the pose puts it (pose error)"},
          {"field.wall_clearance_mm", K::kDouble, &c.field.wall_clearance_mm, 0, 300, "mm",
           "drop points closer than this to a wall face found"},
          {"field.wall_clearance_raw", K::kDouble, &c.field.wall_clearance_raw, 0, 10, "raw",
           "... or this many raw depth steps at the point's depth, if larger"},
          {"field.wall_min_points", K::kInt, &c.field.wall_min_points, 1, 100000, "count",
           "samples (every 2nd row and column) needed to accept a wall face"},
      });
}

// The [label] keys.
void label_specs(Config& c, std::vector<ParamSpec>& out) {
  out.insert(out.end(), {
                            {"label.join_tolerance_mm", K::kDouble, &c.label.join_tolerance_mm, 1, 200, "mm",
                             "neighbours join if within this in every axis (paper: 20)"},
                            {"label.join_tolerance_raw", K::kDouble, &c.label.join_tolerance_raw, 0, 10,
                             "raw", "... or within this many raw depth steps at their depth, if larger"},
                            {"label.max_clusters", K::kInt, &c.label.max_clusters, 16, 100000, "count",
                             "clusters kept per frame"},
                            {"label.stack_min_pixels", K::kInt, &c.label.stack_min_pixels, 1, 100000, "px",
                             "smallest part considered for stacked joins"},
                            {"label.stack_gap_mm", K::kDouble, &c.label.stack_gap_mm, 0, 200, "mm",
                             "stacked parts: upper part starts within this of the lower part's top"},
                            {"label.stack_margin_mm", K::kDouble, &c.label.stack_margin_mm, 0, 300, "mm",
                             "stacked parts: upper centre within the lower footprint grown by this"},
                        });
}

// The [classify] keys.
void classify_specs(Config& c, std::vector<ParamSpec>& out) {
  out.insert(
      out.end(),
      {
          {"classify.min_pixels", K::kInt, &c.classify.min_pixels, 1, 100000, "px",
           "smaller clusters are dismissed (paper: 200)"},
          {"classify.min_element_height_mm", K::kDouble, &c.classify.min_element_height_mm, 0, 200, "mm",
           "lower clusters are floor noise"},
          {"classify.pawn_max_mm", K::kDouble, &c.classify.pawn_max_mm, 10, 1000, "mm",
           "highest point below this: pawn (~50)"},
          {"classify.two_pawns_min_mm", K::kDouble, &c.classify.two_pawns_min_mm, 10, 1000, "mm",
           "two pawns (~100) reach at least this; a highest point between pawn_max_mm and this is no element "
           "(a border wall's top, 70 mm)"},
          {"classify.two_pawns_max_mm", K::kDouble, &c.classify.two_pawns_max_mm, 10, 1000, "mm",
           "... two pawns (~100)"},
          {"classify.king_max_mm", K::kDouble, &c.classify.king_max_mm, 10, 1000, "mm",
           "... king or queen (~250)"},
          {"classify.king_on_pawn_max_mm", K::kDouble, &c.classify.king_on_pawn_max_mm, 10, 1000, "mm",
           "... king on one pawn (~300); above: king on two pawns (~350)"},
          {"classify.slice_min_mm", K::kDouble, &c.classify.slice_min_mm, 0, 300, "mm",
           "socket slice for the circle fit, from (paper: 30)"},
          {"classify.slice_max_mm", K::kDouble, &c.classify.slice_max_mm, 0, 300, "mm", "... to (paper: 35)"},
          {"classify.radius_mm", K::kDouble, &c.classify.radius_mm, 10, 500, "mm",
           "socket radius (paper: 100)"},
          {"classify.radius_tolerance_mm", K::kDouble, &c.classify.radius_tolerance_mm, 0, 200, "mm",
           "accepted radius error (paper: 20)"},
          {"classify.max_fit_rms_mm", K::kDouble, &c.classify.max_fit_rms_mm, 0.1, 200, "mm",
           "residual limit of the circle fit"},
          {"classify.max_fit_rms_raw", K::kDouble, &c.classify.max_fit_rms_raw, 0, 10, "raw",
           "... or this many raw depth steps at the element's range, if larger"},
          {"classify.min_fit_points", K::kInt, &c.classify.min_fit_points, 3, 100000, "count",
           "fewer socket-slice vertices: not an element"},
          {"classify.max_fit_points", K::kInt, &c.classify.max_fit_points, 3, 100000, "count",
           "more socket-slice vertices are thinned evenly to this many"},
          {"classify.max_element_extent_mm", K::kDouble, &c.classify.max_element_extent_mm, 50, 2000, "mm",
           "an element's footprint spans at most this in x and y"},
          {"classify.max_element_extent_raw", K::kDouble, &c.classify.max_element_extent_raw, 0, 20, "raw",
           "... plus this many raw depth steps at the cluster's range"},
          {"classify.fit_method", K::kChoice, &c.classify.fit_method, 0, 2, "-",
           "\"algebraic\" (paper), \"geometric\" or \"known_radius\"", kFitMethods},
          {"classify.robot_min_height_mm", K::kDouble, &c.classify.robot_min_height_mm, 0, 2000, "mm",
           "a cluster that is no element and at least this tall is the enemy robot; lower ones are dropped"},
          {"classify.robot_max_height_mm", K::kDouble, &c.classify.robot_max_height_mm, 100, 3000, "mm",
           "... and one reaching higher is a person, dropped (field.max_height_mm cuts lower on a robot)"},
          {"classify.king_max_upper_width_mm", K::kDouble, &c.classify.king_max_upper_width_mm, 0, 2000, "mm",
           "a king (by height and socket) wider than this across the line of sight above 150 mm is a robot"},
          {"classify.robot_min_width_mm", K::kDouble, &c.classify.robot_min_width_mm, 0, 2000, "mm",
           "a non-element taller than a king's base stack (175 mm) is the robot only if it is at least this "
           "wide "
           "above 150 mm (a partly hidden king's figure is narrower)"},
      });
}

// The [classify] keys of partly hidden elements.
void occlusion_specs(Config& c, std::vector<ParamSpec>& out) {
  auto& k = c.classify;
  out.insert(
      out.end(),
      {
          {"classify.occlusion", K::kBool, &k.occlusion, 0, 1, "-",
           "test an element whose silhouette a nearer object cuts on its visible side, a stack on a "
           "second slice, and give an element the height of a cluster split off above it"},
          {"classify.occluder_margin_mm", K::kDouble, &k.occluder_margin_mm, 1, 1000, "mm",
           "an edge is cut when the pixel beside it is at least this much nearer"},
          {"classify.occluder_gap_px", K::kInt, &k.occluder_gap_px, 0, 64, "px",
           "... past at most this many pixels without depth (the projector's shadow)"},
          {"classify.occluder_border_px", K::kInt, &k.occluder_border_px, 0, 16, "px",
           "slice pixels this close to a cut edge are left out of the fit"},
          {"classify.upper_slice_min_mm", K::kDouble, &k.upper_slice_min_mm, 0, 300, "mm",
           "a stack's second slice when its socket slice is cut or hidden, from"},
          {"classify.upper_slice_max_mm", K::kDouble, &k.upper_slice_max_mm, 0, 300, "mm", "... to"},
          {"classify.split_top_overlap_mm", K::kDouble, &k.split_top_overlap_mm, 0, 300, "mm",
           "a dropped cluster over an element's footprint, reaching down to this much below its top, "
           "is its upper part"},
          {"classify.figure_min_half_width_mm", K::kDouble, &k.figure_min_half_width_mm, 0, 200, "mm",
           "a cut element must show this much beyond its centre (a figure standing there would be "
           "seen), or it is dropped"},
          {"classify.min_faces_ratio", K::kDouble, &k.min_faces_ratio, 0, 5, "ratio",
           "one or two straight faces must fit the socket slice at least this much worse than the "
           "circle, or it is a box's (0: no test)"},
          {"classify.min_faces_ratio_cut", K::kDouble, &k.min_faces_ratio_cut, 0, 5, "ratio",
           "... on a slice cut by a nearer object"},
          {"classify.figure_inset_mm", K::kDouble, &k.figure_inset_mm, 0, 200, "mm",
           "on a cut king, what rises above 150 mm stays this far inside the base's visible edge (a "
           "robot's body reaches it)"},
          {"classify.touching", K::kBool, &k.touching, 0, 1, "-",
           "a cluster that is no element is split along its socket slice, and each part is tested as "
           "a pawn (a pawn touching a box is joined to it only above the slice)"},
          {"classify.touching_join_mm", K::kDouble, &k.touching_join_mm, 0, 200, "mm",
           "slice runs of adjacent rows are one part if their depths differ by at most this"},
          {"classify.touching_join_raw", K::kDouble, &k.touching_join_raw, 0, 20, "raw",
           "... or by this many raw depth steps at their depth, if more"},
          {"classify.touching_top_inset_mm", K::kDouble, &k.touching_top_inset_mm, 0, 100, "mm",
           "a part's height is its highest point this far inside its radius, on its near half"},
          {"classify.touching_height_tolerance_mm", K::kDouble, &k.touching_height_tolerance_mm, 0, 50, "mm",
           "... and must be within this of a pawn's (50 mm) or two pawns' (100 mm)"},
          {"classify.touching_min_top_share", K::kDouble, &k.touching_min_top_share, 0, 1, "ratio",
           "... with at least this share of the points there within 10 mm of it (a flat top)"},
          {"classify.touching_radius_tolerance_mm", K::kDouble, &k.touching_radius_tolerance_mm, 0, 100, "mm",
           "a part's radius is within this of classify.radius_mm"},
          {"classify.touching_radius_tolerance_mm_per_m", K::kDouble, &k.touching_radius_tolerance_mm_per_m,
           0, 100, "mm/m", "... grown by this per metre of range"},
      });
}

// The [can] keys.
void can_specs(Config& c, std::vector<ParamSpec>& out) {
  out.insert(out.end(),
             {
                 {"can.base_id", K::kInt, &c.can.base_id, 0, 0x7F0, "id",
                  "11-bit id of the first message (COMMAND); the protocol uses base_id .. base_id + 13"},
                 {"can.max_detections", K::kInt, &c.can.max_detections, 0, 62, "count",
                  "detections sent per frame, nearest first"},
             });
}

// The [run] keys.
void run_specs(Config& c, std::vector<ParamSpec>& out) {
  out.insert(
      out.end(),
      {
          {"run.can_interface", K::kString, &c.run.can_interface, 0, 15, "-",
           "SocketCAN interface to send on and take poses from, e.g. \"can0\" (\"\" = no CAN)"},
          {"run.rate_hz", K::kDouble, &c.run.rate_hz, 1, 100, "Hz", "loop and status rate"},
          {"run.fifo_priority", K::kInt, &c.run.fifo_priority, 0, 99, "-",
           "SCHED_FIFO priority of the loop (0 = leave the scheduler alone)"},
          {"run.mlock", K::kBool, &c.run.mlock, 0, 1, "-", "lock all memory (mlockall)"},
          {"run.cpu", K::kInt, &c.run.cpu, -1, 1023, "-", "pin the loop to this CPU (-1 = any)"},
          {"run.capture_fifo_priority", K::kInt, &c.run.capture_fifo_priority, 0, 99, "-",
           "SCHED_FIFO priority of the capture thread, which handles libfreenect's USB transfers (0 = "
           "leave the scheduler alone; keep both below 50, the CAN interrupt thread's)"},
          {"run.capture_cpu", K::kInt, &c.run.capture_cpu, -1, 1023, "-",
           "pin the capture thread to this CPU (-1 = any)"},
          {"run.tx_burst", K::kInt, &c.run.tx_burst, 1, 64, "count",
           "CAN frames handed to the controller per 1 ms tick (an MCP2515 queues 10)"},
          {"run.exposure_to_arrival_ms", K::kDouble, &c.run.exposure_to_arrival_ms, 0.0, 200.0, "ms",
           "from a depth frame's exposure to its arrival (readout and USB transfer): poses are looked up "
           "at arrival minus this (docs/robot.md says how to measure it)"},
          {"run.stall_reopen_s", K::kDouble, &c.run.stall_reopen_s, 0.2, 10.0, "s",
           "with the Kinect open and no frame for this long, close it and open it again (STATUS says "
           "stalled after two frame periods)"},
          {"run.blind_fraction", K::kDouble, &c.run.blind_fraction, 0.1, 1.0, "-",
           "share of pixels without depth above which the frame is flagged blind / too close"},
          {"run.log_level", K::kChoice, &c.run.log_level, 0, 5, "-",
           "messages below this level are not logged (--log-level wins)", log_level_names()},
      });
}

constexpr std::string_view kBiasNames[] = {"as-is", "disable", "pull-up", "pull-down"};

// The [gpio] and [match] keys.
void gpio_specs(Config& c, std::vector<ParamSpec>& out) {
  GpioConfig& g = c.gpio;
  out.insert(
      out.end(),
      {
          {"gpio.chip", K::kString, &g.chip, 0, 31, "-",
           "gpiochip whose lines are named below, e.g. \"gpiochip0\" (\"\" = search every chip)"},
          {"gpio.start_cord", K::kString, &g.start_cord, 0, 31, "-",
           "input line of the start cord, e.g. \"GPIO17\" (\"\" = none)"},
          {"gpio.start_cord_active_low", K::kBool, &g.start_cord_active_low, 0, 1, "-",
           "the cord in its socket pulls the line low"},
          {"gpio.team_switch", K::kString, &g.team_switch, 0, 31, "-",
           "input line of the team colour switch: active = blue, inactive = red (\"\" = none)"},
          {"gpio.team_switch_active_low", K::kBool, &g.team_switch_active_low, 0, 1, "-",
           "the switch at blue pulls the line low"},
          {"gpio.status_led", K::kString, &g.status_led, 0, 31, "-",
           "output line of the status LED (\"\" = none)"},
          {"gpio.status_led_active_low", K::kBool, &g.status_led_active_low, 0, 1, "-",
           "the LED lights with the line low"},
          {"gpio.input_bias", K::kChoice, &g.input_bias, 0, 3, "-",
           "bias of the two inputs (pull-up for switches to ground)", kBiasNames},
          {"gpio.debounce_ms", K::kDouble, &g.debounce_ms, 0, 1000, "ms",
           "an input's new level counts once it was stable this long"},
          {"match.length_s", K::kDouble, &c.match.length_s, 1, 600, "s",
           "from the pull of the start cord to the end of the match (MATCH.phase over; 2011 rules: 90)"},
      });
}

bool set_double(const ParamSpec& spec, const toml::node& val, const std::string& key, std::string& error) {
  if (!(val.is_floating_point() || val.is_integer())) {
    error = fmt::format("config: {} must be a number ({}, {} to {})", key, spec.unit, spec.min, spec.max);
    return false;
  }
  const double d = val.value<double>().value_or(NAN);
  if (!(d >= spec.min && d <= spec.max)) {
    error = fmt::format("config: {} = {} out of range [{}, {}] ({})", key, d, spec.min, spec.max, spec.unit);
    return false;
  }
  *static_cast<double*>(spec.target) = d;
  return true;
}

bool set_int(const ParamSpec& spec, const toml::node& val, const std::string& key, std::string& error) {
  if (!val.is_integer()) {
    error = fmt::format("config: {} must be an integer ({}, {} to {})", key, spec.unit, spec.min, spec.max);
    return false;
  }
  const auto i = val.value<std::int64_t>().value_or(0);
  if (!(static_cast<double>(i) >= spec.min && static_cast<double>(i) <= spec.max)) {
    error = fmt::format("config: {} = {} out of range [{}, {}] ({})", key, i, spec.min, spec.max, spec.unit);
    return false;
  }
  *static_cast<int*>(spec.target) = static_cast<int>(i);
  return true;
}

bool set_bool(const ParamSpec& spec, const toml::node& val, const std::string& key, std::string& error) {
  if (!val.is_boolean()) {
    error = fmt::format("config: {} must be true or false", key);
    return false;
  }
  *static_cast<bool*>(spec.target) = val.value<bool>().value_or(false);
  return true;
}

bool name_char(char ch) {
  return (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '_' ||
         ch == '-' || ch == '.';
}

bool set_string(const ParamSpec& spec, const toml::node& val, const std::string& key, std::string& error) {
  const auto str = val.value<std::string>();
  bool ok = str.has_value() && str->size() <= static_cast<std::size_t>(spec.max);
  for (char ch : str.value_or("")) ok = ok && name_char(ch);
  if (!ok) {
    error = fmt::format("config: {} must be a string of at most {} letters, digits, '_', '-', '.'", key,
                        spec.max);
    return false;
  }
  *static_cast<std::string*>(spec.target) = *str;
  return true;
}

bool set_choice(const ParamSpec& spec, const toml::node& val, const std::string& key, std::string& error) {
  const auto str = val.value<std::string>();
  for (std::size_t i = 0; str && i < spec.choices.size(); ++i) {
    if (*str == spec.choices[i]) {
      *static_cast<std::uint8_t*>(spec.target) = static_cast<std::uint8_t>(i);
      return true;
    }
  }
  std::string names;
  for (std::string_view n : spec.choices) names += fmt::format("{}\"{}\"", names.empty() ? "" : ", ", n);
  error = fmt::format("config: {} must be one of {}", key, names);
  return false;
}

bool set_value(const ParamSpec& spec, const toml::node& val, const std::string& key, std::string& error) {
  switch (spec.kind) {
    case K::kDouble:
      return set_double(spec, val, key, error);
    case K::kInt:
      return set_int(spec, val, key, error);
    case K::kBool:
      return set_bool(spec, val, key, error);
    case K::kString:
      return set_string(spec, val, key, error);
    case K::kChoice:
      return set_choice(spec, val, key, error);
  }
  return false;
}

// One [section] of scalar keys.
bool load_section(const std::string& sec, const toml::node& node, const std::vector<ParamSpec>& specs,
                  std::string& error) {
  const toml::table* t = node.as_table();
  if (!t) {
    error = fmt::format("config: unknown top-level key {} (expected a [section])", sec);
    return false;
  }
  for (const auto& [name, val] : *t) {
    const std::string key = sec + "." + std::string(name.str());
    const auto spec =
        std::find_if(specs.begin(), specs.end(), [&](const ParamSpec& s) { return key == s.key; });
    if (spec == specs.end()) {
      error = fmt::format("config: unknown key {}", key);
      return false;
    }
    if (!set_value(*spec, val, key, error)) return false;
  }
  return true;
}

// A value as TOML writes it (toml++: shortest float that reads back the same, strings in double quotes).
template <typename T>
std::string toml_text(const T& v) {
  std::ostringstream ss;
  ss << toml::toml_formatter{toml::value<T>(v), toml::format_flags::relaxed_float_precision};
  return ss.str();
}

std::string value_toml(const ParamSpec& s) {
  switch (s.kind) {
    case K::kDouble:
      return toml_text(*static_cast<const double*>(s.target));
    case K::kInt:
      return toml_text(static_cast<std::int64_t>(*static_cast<const int*>(s.target)));
    case K::kBool:
      return toml_text(*static_cast<const bool*>(s.target));
    case K::kString:
      return toml_text(*static_cast<const std::string*>(s.target));
    case K::kChoice:
      return toml_text(std::string(s.choices[*static_cast<const std::uint8_t*>(s.target)]));
  }
  return "";
}

std::string range_text(const ParamSpec& s) {
  switch (s.kind) {
    case K::kDouble:
      return fmt::format("{} .. {} {}", s.min, s.max, s.unit);
    case K::kInt:
      return fmt::format("integer {} .. {} {}", s.min, s.max, s.unit);
    case K::kBool:
      return "true | false";
    case K::kString:
      return fmt::format("string, at most {} characters", s.max);
    case K::kChoice: {
      std::string r;
      for (std::string_view n : s.choices) r += fmt::format("{}\"{}\"", r.empty() ? "" : " | ", n);
      return r;
    }
  }
  return "";
}

}  // namespace

// The [track] keys: the robots' tracks over frames (docs/tracking.md).
void track_specs(Config& c, std::vector<ParamSpec>& out) {
  TrackConfig& t = c.track;
  out.insert(out.end(), {
                            {"track.enabled", K::kBool, &t.enabled, 0, 1, "-",
                             "track robot detections over frames: an id, a velocity and an age each"},
                            {"track.centre", K::kChoice, &t.centre, 0, kTrackCentreCount - 1, "-",
                             "a robot's measured centre: \"centroid\" (of its visible face), "
                             "\"nearest_plus_half_width\" (its nearest point, half its width further), "
                             "\"median\" or \"trimmed_mean\" (inter-quartile) of its points, "
                             "\"shifted_centroid\" (the centroid plus the track's smoothed offset to the "
                             "nearest point plus half the width) or \"top\" (the middle of its top: the "
                             "beacon support)",
                             kTrackCentres},
                            {"track.offset_smoothing", K::kDouble, &t.offset_smoothing, 0, 1, "-",
                             "shifted_centroid: the share of each frame's offset taken into the track's"},
                            {"track.accel_sigma_mm_s2", K::kDouble, &t.accel_sigma_mm_s2, 1, 100000, "mm/s^2",
                             "the filter's process noise: a white acceleration"},
                            {"track.measurement_sigma_mm", K::kDouble, &t.measurement_sigma_mm, 1, 1000, "mm",
                             "the measured centre's noise"},
                            {"track.gate_mm", K::kDouble, &t.gate_mm, 10, 5000, "mm",
                             "a detection joins a track within this of its prediction"},
                            {"track.gate_sigmas", K::kDouble, &t.gate_sigmas, 0, 100, "count",
                             "... or this many of the prediction's sigmas, if more"},
                            {"track.max_missed", K::kInt, &t.max_missed, 0, 300, "frames",
                             "a track not seen for more frames than this is dropped"},
                            {"track.max_gap_s", K::kDouble, &t.max_gap_s, 0.01, 10, "s",
                             "a longer gap between frames starts every track again"},
                            {"track.initial_speed_sigma_mm_s", K::kDouble, &t.initial_speed_sigma_mm_s, 1,
                             10000, "mm/s", "a new track's velocity uncertainty"},
                        });
}

// The [station] keys: a Kinect beside the field (docs/station.md).
void station_specs(Config& c, std::vector<ParamSpec>& out) {
  StationConfig& s = c.station;
  out.insert(out.end(),
             {
                 {"station.x_mm", K::kDouble, &s.x_mm, -10000, 10000, "mm",
                  "station mode: the optical centre on the field, field x (station calibrate)"},
                 {"station.y_mm", K::kDouble, &s.y_mm, -10000, 10000, "mm", "... field y"},
                 {"station.height_mm", K::kDouble, &s.height_mm, 100, 3000, "mm",
                  "... above the floor (a tripod or a beacon mast)"},
                 {"station.pitch_deg", K::kDouble, &s.pitch_deg, 0, 90, "deg",
                  "tilt of the optical axis below horizontal"},
                 {"station.roll_deg", K::kDouble, &s.roll_deg, -30, 30, "deg",
                  "roll about the optical axis, left side up"},
                 {"station.yaw_deg", K::kDouble, &s.yaw_deg, -180, 180, "deg",
                  "the optical axis counter-clockwise from field +x"},
                 {"station.floor_margin_mm", K::kDouble, &s.floor_margin_mm, 0, 300, "mm",
                  "points must be this far above the floor (seen from above its noise is higher)"},
                 {"station.max_height_mm", K::kDouble, &s.max_height_mm, 50, 3000, "mm",
                  "points up to this high are kept (people are seen whole)"},
                 {"station.robot_max_height_mm", K::kDouble, &s.robot_max_height_mm, 100, 3000, "mm",
                  "a cluster reaching higher is a person, not a robot"},
                 {"station.track_centre", K::kChoice, &s.track_centre, 0, kTrackCentreCount - 1, "-",
                  "a robot's measured centre, as track.centre (from above, its top shows)", kTrackCentres},
             });
}

Config station_pipeline_config(const Config& cfg) {
  Config c = cfg;
  c.mount = MountConfig{};
  c.mount.pitch_deg = cfg.station.pitch_deg;
  c.mount.roll_deg = cfg.station.roll_deg;
  c.mount.height_mm = cfg.station.height_mm;
  c.field.floor_margin_mm = cfg.station.floor_margin_mm;
  c.field.max_height_mm = cfg.station.max_height_mm;
  c.classify.robot_max_height_mm = cfg.station.robot_max_height_mm;
  c.track.centre = cfg.station.track_centre;
  return c;
}

Pose2D station_pose(const StationConfig& s) {
  return {static_cast<float>(s.x_mm), static_cast<float>(s.y_mm),
          static_cast<float>(s.yaw_deg * std::numbers::pi / 180.0)};
}

std::vector<ParamSpec> param_specs(Config& c) {
  std::vector<ParamSpec> out;
  device_specs(c, out);
  mount_specs(c, out);
  attitude_specs(c, out);
  floor_specs(c, out);
  field_specs(c, out);
  label_specs(c, out);
  classify_specs(c, out);
  occlusion_specs(c, out);
  track_specs(c, out);
  can_specs(c, out);
  run_specs(c, out);
  gpio_specs(c, out);
  station_specs(c, out);
  return out;
}

bool validate_config(const Config& c, std::string& error) {
  const ClassifyConfig& k = c.classify;
  if (!(k.min_element_height_mm < k.pawn_max_mm && k.pawn_max_mm <= k.two_pawns_min_mm &&
        k.two_pawns_min_mm < k.two_pawns_max_mm && k.two_pawns_max_mm < k.king_max_mm &&
        k.king_max_mm < k.king_on_pawn_max_mm)) {
    error =
        "config: class heights must increase: classify.min_element_height_mm < pawn_max_mm <= "
        "two_pawns_min_mm < two_pawns_max_mm < "
        "king_max_mm < king_on_pawn_max_mm";
    return false;
  }
  if (k.slice_min_mm >= k.slice_max_mm) {
    error = "config: classify.slice_min_mm must be below classify.slice_max_mm";
    return false;
  }
  if (k.upper_slice_min_mm >= k.upper_slice_max_mm) {
    error = "config: classify.upper_slice_min_mm must be below classify.upper_slice_max_mm";
    return false;
  }
  if (c.device.min_depth_mm >= c.device.max_depth_mm) {
    error = "config: device.min_depth_mm must be below device.max_depth_mm";
    return false;
  }
  if (c.field.floor_margin_mm >= c.field.max_height_mm) {
    error = "config: field.floor_margin_mm must be below field.max_height_mm";
    return false;
  }
  if (2.0 * c.field.margin_mm >= std::min(c.field.field_length_mm, c.field.field_width_mm)) {
    error = "config: field.margin_mm must be below half of field.length_mm and field.width_mm";
    return false;
  }
  if (c.station.floor_margin_mm >= c.station.robot_max_height_mm) {
    error = "config: station.floor_margin_mm must be below station.robot_max_height_mm";
    return false;
  }
  if (c.station.robot_max_height_mm >= c.station.max_height_mm) {
    error =
        "config: station.robot_max_height_mm must be below station.max_height_mm (a person is seen whole)";
    return false;
  }
  if (c.floor.final_band_mm > c.floor.search_band_mm) {
    error = "config: floor.final_band_mm must not exceed floor.search_band_mm";
    return false;
  }
  return true;
}

bool load_config_text(const std::string& text, const std::string& source, Config& cfg, std::string& error) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    error = fmt::format("config: {}:{}:{}: {}", source, e.source().begin.line, e.source().begin.column,
                        e.description());
    return false;
  }
  Config c = cfg;
  std::vector<ParamSpec> specs = param_specs(c);
  for (const auto& [section, node] : root) {
    const std::string sec(section.str());
    if (sec == "self_mask" || sec == "static_map") {
      if (!load_boxes(node, sec.c_str(), sec == "self_mask" ? c.field.self_mask : c.field.static_map, error))
        return false;
      continue;
    }
    if (!load_section(sec, node, specs, error)) return false;
  }
  if (!validate_config(c, error)) return false;
  cfg = c;
  return true;
}

bool load_config_file(const std::string& path, Config& cfg, std::string& error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = fmt::format("config: cannot open {}", path);
    return false;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return load_config_text(ss.str(), path, cfg, error);
}

std::string default_config_toml() {
  Config c;
  std::vector<ParamSpec> specs = param_specs(c);
  std::string out =
      "# kinect-perception configuration: every key, its default, unit and allowed range.\n"
      "# Generated by `kinect-perception config`; a file may set any subset of these keys.\n";
  std::string section;
  for (const ParamSpec& s : specs) {
    const std::string_view key(s.key);
    const std::string_view sec = key.substr(0, key.find('.'));
    if (sec != section) {
      out += fmt::format("\n[{}]\n", sec);
      section = sec;
    }
    out += fmt::format("# {} [{}]\n{} = {}\n", s.doc, range_text(s), key.substr(key.find('.') + 1),
                       value_toml(s));
  }
  out +=
      "\n# Self-mask: robot-frame boxes (mm; z = height above the floor) of our own robot in view, e.g.\n"
      "# [[self_mask]]\n# x_min_mm = 0.0\n# x_max_mm = 150.0\n# y_min_mm = -120.0\n# y_max_mm = 120.0\n"
      "# z_min_mm = 0.0\n# z_max_mm = 400.0\n"
      "\n# Static map: field-frame boxes (mm) of fixed field parts, grown by field.static_map_inflate_mm, "
      "e.g.\n"
      "# [[static_map]]\n# x_min_mm = 400.0\n# x_max_mm = 422.0\n# y_min_mm = 1700.0\n# y_max_mm = 2100.0\n"
      "# z_min_mm = 0.0\n# z_max_mm = 100.0\n"
      "# A box with colour = \"red\" or \"blue\" is masked only for the robot of that colour (the team "
      "switch,\n"
      "# gpio.team_switch): its start area and the elements stacked in it.\n";
  out += box_list_toml(c.field.self_mask, "self_mask");
  out += box_list_toml(c.field.static_map, "static_map");
  return out;
}

}  // namespace kp
