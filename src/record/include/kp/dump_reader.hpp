// Reader of fakenect-layout dumps (INDEX.txt + d-*.pgm + a-*.dump), strict and bounded, for firmware.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "kp/attitude.hpp"

namespace kp {

inline constexpr char kDepthHeader[] = "P5 640 480 65535\n";  ///< fakenect's exact 17-byte depth header
inline constexpr std::size_t kDepthHeaderBytes = 17;
inline constexpr std::size_t kDepthFileBytes = kDepthHeaderBytes + 640u * 480u * 2u;
inline constexpr std::size_t kAccelFileBytes = 12;

/// One INDEX.txt line.
struct DumpEntry {
  enum class Kind : std::uint8_t { kDepth, kRgb, kAccel };
  Kind kind = Kind::kDepth;
  std::string name;                    ///< file name as listed
  std::string path;                    ///< DIR/name
  int line = 0;                        ///< 1-based INDEX.txt line
  double host_time_s = 0.0;            ///< wall-clock time of recording (s)
  std::uint32_t device_timestamp = 0;  ///< Kinect timestamp (60 MHz ticks, wraps)
};

/// Raw freenect_raw_tilt_state as fakenect-record writes it.
struct AccelSample {
  std::int16_t accel_x = 0;      ///< counts (819 per g)
  std::int16_t accel_y = 0;      ///< counts
  std::int16_t accel_z = 0;      ///< counts
  std::int8_t tilt_angle = 0;    ///< motor angle (0.5 degree units)
  std::int32_t tilt_status = 0;  ///< 0 stopped, 1 limit, 4 moving
  /// True when all three axes read zero (models 1473 / Kinect for Windows without audio firmware).
  bool all_zero() const { return accel_x == 0 && accel_y == 0 && accel_z == 0; }
  /// The sample in g (libfreenect's 819 counts per g).
  AccelG in_g() const {
    constexpr float kCountsPerG = 819.0f;
    return {accel_x / kCountsPerG, accel_y / kCountsPerG, accel_z / kCountsPerG};
  }
  /// A sample in g as the counts a recording stores (the motor's tilt not known: 0).
  static AccelSample from_g(const AccelG& g) {
    auto c = [](float v) { return static_cast<std::int16_t>(std::lround(v * 819.0f)); };
    return {c(g.x_g), c(g.y_g), c(g.z_g), 0, 0};
  }
};

/// A validated dump: open() checks the index and every file's name, presence and size.
class DumpReader {
 public:
  /// Validates DIR/INDEX.txt; false with a message naming the file and line on failure.
  bool open(const std::string& dir, std::string& error);

  const std::vector<DumpEntry>& entries() const { return entries_; }
  std::size_t depth_count() const { return depth_count_; }
  const std::string& dir() const { return dir_; }

  /// Reads one depth file into 640*480 values, checking the header and that every value is <= 2047.
  /// Does not allocate.
  static bool read_depth(const DumpEntry& e, std::uint16_t* out, std::string& error);

  /// Reads one 12-byte accelerometer file.
  static bool read_accel(const DumpEntry& e, AccelSample& out, std::string& error);

  /// The accelerometer file taken with the depth frame of entry index k: the first `a-` line after its `d-`
  /// line and before the next depth line (fakenect-record samples the accelerometer after each events call,
  /// stamped with the frame's timestamp), else the last one before it since the previous depth line; null if
  /// neither exists.
  const DumpEntry* accel_for(std::size_t k) const;
  /// That file's sample in g, or nothing when there is none; false with a message when it cannot be read
  /// (out then stays empty: the frame goes on without it).
  bool read_accel_for(std::size_t k, std::optional<AccelG>& out, std::string& error) const;

 private:
  void pair_accel();

  std::string dir_;
  std::vector<DumpEntry> entries_;
  std::vector<int> accel_of_;  ///< per entry: the index of its depth frame's accelerometer entry, or -1
  std::size_t depth_count_ = 0;
};

/// Parses a fakenect file name "d-<host>-<ts>.pgm" etc.; false if it does not match the layout.
bool parse_dump_name(const std::string& name, DumpEntry& out);

}  // namespace kp
