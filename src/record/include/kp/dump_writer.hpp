// Writer of fakenect-layout dumps, so synthetic scenes replay exactly like recorded ones.
#pragma once

#include <cstdint>
#include <string>

#include "kp/dump_reader.hpp"

namespace kp {

/// Writes d-*.pgm / a-*.dump files and INDEX.txt into a new or empty directory.
class DumpWriter {
 public:
  bool open(const std::string& dir, std::string& error);
  bool write_depth(const std::uint16_t* raw, double host_time_s, std::uint32_t device_timestamp,
                   std::string& error);
  bool write_accel(const AccelSample& a, double host_time_s, std::uint32_t device_timestamp,
                   std::string& error);
  /// Writes INDEX.txt; the dump is complete only after this.
  bool close(std::string& error);

 private:
  bool write_file(const std::string& name, const void* a, std::size_t na, const void* b, std::size_t nb,
                  std::string& error);
  std::string dir_;
  std::string index_;
};

}  // namespace kp
