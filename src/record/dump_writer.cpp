// Writes fakenect dumps: exact 17-byte header, little-endian pixels, accelerometer records, INDEX.txt last.
#include "kp/dump_writer.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <vector>

namespace kp {

bool DumpWriter::open(const std::string& dir, std::string& error, bool index_as_you_go) {
  dir_ = dir;
  index_.clear();
  as_you_go_ = index_as_you_go;
  index_bytes_ = 0;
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
  const int err = errno;
  if (f) ok = (std::fclose(f) == 0) && ok;
  if (!ok) {
    error = fmt::format("dump: cannot write {}: {}", path, std::strerror(errno ? errno : err));
    if (f) std::remove(path.c_str());  // no partial file is left behind
  }
  return ok;
}

// Appends a complete file's name to INDEX.txt; a line that cannot be written whole is cut off again.
bool DumpWriter::add_to_index(const std::string& name, std::string& error) {
  if (!as_you_go_) {
    index_ += name + "\n";
    return true;
  }
  const std::string path = dir_ + "/INDEX.txt", line = name + "\n";
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  const bool ok = fd >= 0 && ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size());
  if (fd >= 0 && !ok) (void)::ftruncate(fd, static_cast<off_t>(index_bytes_));
  if (fd >= 0 && ::close(fd) != 0 && ok) {
    error = fmt::format("dump: cannot write {}: {}", path, std::strerror(errno));
    return false;
  }
  if (!ok) {
    error = fmt::format("dump: cannot write {}: {}", path, std::strerror(errno));
    return false;
  }
  index_bytes_ += line.size();
  return true;
}

bool DumpWriter::write_depth(const std::uint16_t* raw, double host_time_s, std::uint32_t ts,
                             std::string& error) {
  const std::string name = fmt::format("d-{:.6f}-{}.pgm", host_time_s, ts);
  constexpr std::size_t kBytes = 640u * 480u * 2u;
  bool ok = false;
  if constexpr (std::endian::native == std::endian::big) {
    std::vector<std::uint16_t> le(raw, raw + 640 * 480);
    for (auto& v : le) v = static_cast<std::uint16_t>((v >> 8) | (v << 8));
    ok = write_file(name, kDepthHeader, kDepthHeaderBytes, le.data(), kBytes, error);
  } else {
    ok = write_file(name, kDepthHeader, kDepthHeaderBytes, raw, kBytes, error);
  }
  return ok && add_to_index(name, error);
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
  return write_file(name, b, sizeof b, nullptr, 0, error) && add_to_index(name, error);
}

bool DumpWriter::close(std::string& error) {
  if (as_you_go_) {  // INDEX.txt is complete already; an empty recording still gets one
    const int fd = ::open((dir_ + "/INDEX.txt").c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd < 0 || ::close(fd) != 0) {
      error = fmt::format("dump: cannot write {}/INDEX.txt: {}", dir_, std::strerror(errno));
      return false;
    }
    return true;
  }
  return write_file("INDEX.txt", index_.data(), index_.size(), nullptr, 0, error);
}

}  // namespace kp
