// Writer of fakenect-layout dumps, so synthetic scenes replay exactly like recorded ones.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "kp/dump_reader.hpp"

namespace kp {

/// Writes d-*.pgm / a-*.dump files and INDEX.txt into a new or empty directory.
class DumpWriter {
 public:
  /// With index_as_you_go, each file's name is appended to INDEX.txt as soon as the file is complete, so
  /// that the dump is valid at every moment (a recorder stopped by a full disk or killed); else INDEX.txt is
  /// written by close(). A file that cannot be written whole is removed.
  bool open(const std::string& dir, std::string& error, bool index_as_you_go = false);
  bool write_depth(const std::uint16_t* raw, double host_time_s, std::uint32_t device_timestamp,
                   std::string& error);
  bool write_accel(const AccelSample& a, double host_time_s, std::uint32_t device_timestamp,
                   std::string& error);
  /// Writes INDEX.txt; the dump is complete only after this.
  bool close(std::string& error);

 private:
  bool write_file(const std::string& name, const void* a, std::size_t na, const void* b, std::size_t nb,
                  std::string& error);
  bool add_to_index(const std::string& name, std::string& error);
  std::string dir_;
  std::string index_;
  bool as_you_go_ = false;
  std::uint64_t index_bytes_ = 0;  ///< INDEX.txt's complete lines (as you go)
};

}  // namespace kp
