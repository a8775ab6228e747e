// Writes fakenect dumps: exact 17-byte header, little-endian pixels, accelerometer records, INDEX.txt last.
#include "kp/dump_writer.hpp"

#include <fmt/format.h>
#include <sys/stat.h>

#include <bit>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <vector>

namespace kp {

bool DumpWriter::open(const std::string& dir, std::string& error) {
  dir_ = dir;
  index_.clear();
  if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) {
    error = fmt::format("dump: cannot create {}: {}", dir, std::strerror(errno));
    return false;
  }
  struct stat st {};
  if (::stat((dir + "/INDEX.txt").c_str(), &st) == 0) {
    error = fmt::format("dump: {} already holds a dump (INDEX.txt exists)", dir);
    return false;
  }
  return true;
}

bool DumpWriter::write_file(const std::string& name, const void* a, std::size_t na, const void* b,
                            std::size_t nb, std::string& error) {
  const std::string path = dir_ + "/" + name;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  bool ok = f && std::fwrite(a, 1, na, f) == na && (nb == 0 || std::fwrite(b, 1, nb, f) == nb);
  if (f) ok = (std::fclose(f) == 0) && ok;
  if (!ok) error = fmt::format("dump: cannot write {}", path);
  return ok;
}

bool DumpWriter::write_depth(const std::uint16_t* raw, double host_time_s, std::uint32_t ts,
                             std::string& error) {
  const std::string name = fmt::format("d-{:.6f}-{}.pgm", host_time_s, ts);
  std::vector<std::uint16_t> le(raw, raw + 640 * 480);
  if constexpr (std::endian::native == std::endian::big) {
    for (auto& v : le) v = static_cast<std::uint16_t>((v >> 8) | (v << 8));
  }
  if (!write_file(name, kDepthHeader, kDepthHeaderBytes, le.data(), le.size() * 2, error)) return false;
  index_ += name + "\n";
  return true;
}

bool DumpWriter::write_accel(const AccelSample& a, double host_time_s, std::uint32_t ts, std::string& error) {
  const std::string name = fmt::format("a-{:.6f}-{}.dump", host_time_s, ts);
  unsigned char b[kAccelFileBytes] = {};
  auto put16 = [&](int o, std::int16_t v) {
    b[o] = static_cast<unsigned char>(v & 0xff);
    b[o + 1] = static_cast<unsigned char>((v >> 8) & 0xff);
  };
  put16(0, a.accel_x);
  put16(2, a.accel_y);
  put16(4, a.accel_z);
  b[6] = static_cast<unsigned char>(a.tilt_angle);
  const auto st = static_cast<std::uint32_t>(a.tilt_status);
  for (int k = 0; k < 4; ++k) b[8 + k] = static_cast<unsigned char>((st >> (8 * k)) & 0xff);
  if (!write_file(name, b, sizeof b, nullptr, 0, error)) return false;
  index_ += name + "\n";
  return true;
}

bool DumpWriter::close(std::string& error) {
  return write_file("INDEX.txt", index_.data(), index_.size(), nullptr, 0, error);
}

}  // namespace kp
