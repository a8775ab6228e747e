// The firmware configuration: defaults in code, overridden by one TOML file, every key validated.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "kp/can_config.hpp"
#include "kp/log.hpp"
#include "kp/pipeline.hpp"

namespace kp {

/// Parameters of `kinect-perception run` (command-line options override them).
struct RunConfig {
  std::string can_interface;  ///< SocketCAN interface ("" = no CAN)
  double rate_hz = 30.0;      ///< loop and status rate (Hz)
  int fifo_priority = 0;      ///< SCHED_FIFO priority (0 = leave the scheduler alone)
  bool mlock = false;         ///< mlockall
  int cpu = -1;               ///< CPU to pin the loop to (-1 = any)
  int capture_fifo_priority =
      0;                 ///< SCHED_FIFO priority of the capture thread (0 = leave the scheduler alone)
  int capture_cpu = -1;  ///< CPU to pin the capture thread to (-1 = any)
  int tx_burst = 8;      ///< CAN frames per 1 ms pacing tick
  double exposure_to_arrival_ms = 33.3;  ///< a frame's exposure to its arrival: readout and transfer (ms)
  double stall_reopen_s = 1.0;  ///< no frame for this long with the Kinect open: close and reopen it (s)
  double blind_fraction = 0.8;  ///< more pixels without depth than this: the "blind / too close" flag
  LogLevel log_level = LogLevel::kInfo;  ///< messages below this level are not logged
};

/// How an input line is biased (libgpiod's request flags).
enum class GpioBias : std::uint8_t { kAsIs = 0, kDisable = 1, kPullUp = 2, kPullDown = 3 };

/// The board's GPIO lines, found by name through libgpiod; a line named "" is not used, and with none the
/// firmware runs without GPIO (and sends no MATCH).
struct GpioConfig {
  std::string chip;                       ///< the gpiochip to search ("" = every chip)
  std::string start_cord;                 ///< input line: active while the start cord is in its socket
  bool start_cord_active_low = true;      ///< the cord in pulls the line low (a switch to ground)
  std::string team_switch;                ///< input line: active = blue, inactive = red
  bool team_switch_active_low = false;    ///< blue pulls the line low
  std::string status_led;                 ///< output line: the status LED
  bool status_led_active_low = false;     ///< the LED lights with the line low
  GpioBias input_bias = GpioBias::kAsIs;  ///< the inputs' bias (pull-up for switches to ground)
  double debounce_ms = 30.0;              ///< an input's new level counts once stable this long (ms)
  bool any() const { return !start_cord.empty() || !team_switch.empty() || !status_led.empty(); }
};

/// The match, as the start cord times it.
struct MatchConfig {
  double length_s = 90.0;  ///< from the pull of the cord to the end of the match (2011 rules: 90 s)
};

/// A Kinect beside the field instead of on a robot (`kinect-perception station`, docs/station.md): where it
/// stands and looks, as `station calibrate` finds it, and what on the field is a robot. The robot's pose
/// becomes the station's place and the mount its tilt and height.
struct StationConfig {
  double x_mm = -200.0;           ///< the optical centre on the field, field x (mm)
  double y_mm = -200.0;           ///< ... field y (mm)
  double height_mm = 1500.0;      ///< ... above the floor (mm; up to 3000: a tripod or a beacon mast)
  double pitch_deg = 30.0;        ///< tilt of the optical axis below horizontal (degrees)
  double roll_deg = 0.0;          ///< roll about the optical axis, left side up (degrees)
  double yaw_deg = 36.0;          ///< the optical axis counter-clockwise from field +x (degrees)
  double floor_margin_mm = 50.0;  ///< points must be this far above the floor (mm; seen from above, the
                                  ///< floor's noise reaches higher than on a robot, and elements are no
                                  ///< concern)
  double max_height_mm = 2000.0;  ///< points up to this high are kept, so that people are seen whole (mm)
  double robot_max_height_mm = 600.0;            ///< a cluster reaching higher is a person, not a robot (mm)
  TrackCentre track_centre = TrackCentre::kTop;  ///< a robot's measured centre (from above its top shows)
};

/// Every parameter of the firmware: the stages' (PipelineConfig), the CAN output, the loop, the GPIO lines,
/// the match and the station mode.
struct Config : PipelineConfig {
  CanConfig can;
  RunConfig run;
  GpioConfig gpio;
  MatchConfig match;
  StationConfig station;
};

/// The pipeline's config for the station mode: the mount is the station's tilt and height (no yaw or offset:
/// the yaw is the pose's), points are kept from station.floor_margin_mm up to station.max_height_mm and
/// taller clusters are people; robots are tracked by station.track_centre.
Config station_pipeline_config(const Config& cfg);
/// The station's place on the field as the pipeline's pose (heading = the station's yaw).
Pose2D station_pose(const StationConfig& s);

/// One documented scalar parameter of the config file.
struct ParamSpec {
  enum class Kind { kDouble, kInt, kBool, kChoice, kString };
  const char* key;  ///< "section.name"
  Kind kind;
  void* target;  ///< field in a Config
  double min;    ///< allowed range (inclusive) for numbers
  double max;
  const char* unit;
  const char* doc;
  std::span<const std::string_view> choices = {};  ///< kChoice: the names, in the order of the enum's values
};

/// The table of all scalar parameters, pointing into cfg.
std::vector<ParamSpec> param_specs(Config& cfg);

/// Loads a TOML file over the defaults. On error returns false and sets error to a message that names the key
/// and the allowed range (or the file, line and column of a syntax error).
bool load_config_file(const std::string& path, Config& cfg, std::string& error);

/// The same from TOML text (source names it in messages).
bool load_config_text(const std::string& text, const std::string& source, Config& cfg, std::string& error);

/// Cross-parameter checks (ordering of thresholds and the like); false with a message on failure.
bool validate_config(const Config& cfg, std::string& error);

/// A documented TOML file holding the defaults: every key with its unit and allowed range.
std::string default_config_toml();

}  // namespace kp
