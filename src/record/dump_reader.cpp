// Strict fakenect dump reader: every failure names the file (and INDEX.txt line); never reads past an end.
#include "kp/dump_reader.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <charconv>
#include <cstring>

namespace kp {

namespace {

constexpr std::size_t kMaxIndexBytes = 64u << 20;

// Reads exactly n bytes; false on a short read or an error.
bool read_exact(int fd, void* buf, std::size_t n) {
  auto* p = static_cast<char*>(buf);
  while (n > 0) {
    const ssize_t r = ::read(fd, p, n);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    p += r;
    n -= static_cast<std::size_t>(r);
  }
  return true;
}

class Fd {
 public:
  explicit Fd(const std::string& path) : fd_(::open(path.c_str(), O_RDONLY | O_CLOEXEC)) {}
  ~Fd() {
    if (fd_ >= 0) ::close(fd_);
  }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }

 private:
  int fd_;
};

}  // namespace

bool parse_dump_name(const std::string& name, DumpEntry& out) {
  if (name.size() < 8 || name[1] != '-') return false;
  const char k = name[0];
  std::string_view ext;
  if (k == 'd') {
    out.kind = DumpEntry::Kind::kDepth;
    ext = ".pgm";
  } else if (k == 'r') {
    out.kind = DumpEntry::Kind::kRgb;
    ext = ".ppm";
  } else if (k == 'a') {
    out.kind = DumpEntry::Kind::kAccel;
    ext = ".dump";
  } else {
    return false;
  }
  const std::string_view s(name);
  if (s.size() <= ext.size() + 2 || s.substr(s.size() - ext.size()) != ext) return false;
  const std::string_view body = s.substr(2, s.size() - 2 - ext.size());  // "<host>-<ts>"
  const std::size_t dash = body.rfind('-');
  if (dash == std::string_view::npos || dash == 0 || dash + 1 >= body.size()) return false;
  const std::string_view host = body.substr(0, dash), ts = body.substr(dash + 1);
  for (char ch : host)
    if (!(ch >= '0' && ch <= '9') && ch != '.') return false;
  for (char ch : ts)
    if (!(ch >= '0' && ch <= '9')) return false;
  double h = 0.0;
  std::uint32_t t = 0;
  if (std::from_chars(host.data(), host.data() + host.size(), h).ec != std::errc{}) return false;
  const auto r = std::from_chars(ts.data(), ts.data() + ts.size(), t);
  if (r.ec != std::errc{} || r.ptr != ts.data() + ts.size()) return false;
  out.host_time_s = h;
  out.device_timestamp = t;
  out.name = name;
  return true;
}

bool DumpReader::open(const std::string& dir, std::string& error) {
  dir_ = dir;
  entries_.clear();
  depth_count_ = 0;
  const std::string index = dir + "/INDEX.txt";
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    error = fmt::format("dump: {} is not a directory", dir);
    return false;
  }
  Fd fd(index);
  if (fd.get() < 0 || ::fstat(fd.get(), &st) != 0) {
    error = fmt::format("dump: cannot open {}: {}", index, std::strerror(errno));
    return false;
  }
  if (static_cast<std::size_t>(st.st_size) > kMaxIndexBytes) {
    error =
        fmt::format("dump: {} is {} bytes, larger than the {} allowed", index, st.st_size, kMaxIndexBytes);
    return false;
  }
  std::string text(static_cast<std::size_t>(st.st_size), '\0');
  if (!read_exact(fd.get(), text.data(), text.size())) {
    error = fmt::format("dump: cannot read {}", index);
    return false;
  }
  if (text.empty()) {
    error = fmt::format("dump: {} is empty", index);
    return false;
  }
  std::size_t pos = 0;
  int line = 0;
  while (pos < text.size()) {
    ++line;
    std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) nl = text.size();
    const std::string name = text.substr(pos, nl - pos);
    pos = nl + 1;
    if (name.empty()) {
      error = fmt::format("dump: {}:{}: blank line (fakenect would stop playback here)", index, line);
      return false;
    }
    if (name.find('\r') != std::string::npos) {
      error = fmt::format("dump: {}:{}: CR in line (CRLF line endings; fakenect exits on them)", index, line);
      return false;
    }
    DumpEntry e;
    if (name.find('/') != std::string::npos || !parse_dump_name(name, e)) {
      error = fmt::format(
          "dump: {}:{}: '{}' is not a fakenect file name (d-<time>-<ts>.pgm, r-...ppm, a-...dump)", index,
          line, name);
      return false;
    }
    e.line = line;
    e.path = dir;
    e.path += '/';
    e.path += name;
    struct stat fst {};
    if (::stat(e.path.c_str(), &fst) != 0 || !S_ISREG(fst.st_mode)) {
      error = fmt::format("dump: {}:{}: listed file {} is missing", index, line, e.path);
      return false;
    }
    // (a depth or accelerometer file of the wrong size is reported when its frame is read: a recording cut
    // short keeps every complete frame)
    if (e.kind == DumpEntry::Kind::kDepth) ++depth_count_;
    entries_.push_back(std::move(e));
  }
  if (depth_count_ == 0) {
    error = fmt::format("dump: {} lists no depth frame", index);
    return false;
  }
  pair_accel();
  return true;
}

// Each depth entry's accelerometer entry (accel_for()).
void DumpReader::pair_accel() {
  accel_of_.assign(entries_.size(), -1);
  int before = -1;  // the last accelerometer entry since the previous depth entry
  for (std::size_t k = 0; k < entries_.size(); ++k) {
    if (entries_[k].kind == DumpEntry::Kind::kAccel) before = static_cast<int>(k);
    if (entries_[k].kind != DumpEntry::Kind::kDepth) continue;
    int pick = before;
    for (std::size_t j = k + 1; j < entries_.size() && entries_[j].kind != DumpEntry::Kind::kDepth; ++j) {
      if (entries_[j].kind == DumpEntry::Kind::kAccel) {
        pick = static_cast<int>(j);
        break;
      }
    }
    accel_of_[k] = pick;
    before = -1;
  }
}

bool DumpReader::read_accel_for(std::size_t k, std::optional<AccelG>& out, std::string& error) const {
  out.reset();
  const DumpEntry* e = accel_for(k);
  if (!e) return true;
  AccelSample a;
  if (!read_accel(*e, a, error)) return false;
  out = a.in_g();
  return true;
}

const DumpEntry* DumpReader::accel_for(std::size_t k) const {
  if (k >= accel_of_.size() || accel_of_[k] < 0) return nullptr;
  return &entries_[static_cast<std::size_t>(accel_of_[k])];
}

bool DumpReader::read_depth(const DumpEntry& e, std::uint16_t* out, std::string& error) {
  Fd fd(e.path);
  if (fd.get() < 0) {
    error = fmt::format("dump: cannot open {}: {}", e.path, std::strerror(errno));
    return false;
  }
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0 || static_cast<std::size_t>(st.st_size) != kDepthFileBytes) {
    error = fmt::format("dump: {} is {} bytes, a depth file has {} (17-byte header + 640x480x2){}", e.path,
                        st.st_size, kDepthFileBytes,
                        static_cast<std::size_t>(st.st_size) < kDepthFileBytes
                            ? ": cut short (the recorder stopped or the disk filled up)"
                            : "");
    return false;
  }
  char header[kDepthHeaderBytes];
  if (!read_exact(fd.get(), header, sizeof header)) {
    error = fmt::format("dump: {}: shorter than the 17-byte header", e.path);
    return false;
  }
  if (std::memcmp(header, kDepthHeader, kDepthHeaderBytes) != 0) {
    error = fmt::format("dump: {}: header is not exactly 'P5 640 480 65535\\n'", e.path);
    return false;
  }
  if (!read_exact(fd.get(), out, 640u * 480u * 2u)) {
    error = fmt::format("dump: {}: truncated pixel data", e.path);
    return false;
  }
  char extra;
  if (::read(fd.get(), &extra, 1) > 0) {
    error = fmt::format("dump: {}: extra bytes after the 640x480 pixels", e.path);
    return false;
  }
  if constexpr (std::endian::native == std::endian::big) {
    for (int i = 0; i < 640 * 480; ++i) out[i] = static_cast<std::uint16_t>((out[i] >> 8) | (out[i] << 8));
  }
  std::uint16_t bad = 0;
  for (int i = 0; i < 640 * 480; ++i) bad |= static_cast<std::uint16_t>(out[i] & ~0x07ffu);
  if (bad) {
    for (int i = 0; i < 640 * 480; ++i) {
      if (out[i] > 2047) {
        error = fmt::format(
            "dump: {}: pixel ({}, {}) is {}, above the 11-bit maximum 2047 (not a raw depth dump?)", e.path,
            i % 640, i / 640, out[i]);
        return false;
      }
    }
  }
  return true;
}

bool DumpReader::read_accel(const DumpEntry& e, AccelSample& out, std::string& error) {
  Fd fd(e.path);
  unsigned char b[kAccelFileBytes];
  struct stat st {};
  if (fd.get() < 0 || ::fstat(fd.get(), &st) != 0 ||
      static_cast<std::size_t>(st.st_size) != kAccelFileBytes || !read_exact(fd.get(), b, sizeof b)) {
    error = fmt::format("dump: {}: not the 12 bytes of an accelerometer file", e.path);
    return false;
  }
  auto i16 = [&](int o) { return static_cast<std::int16_t>(b[o] | (b[o + 1] << 8)); };
  out.accel_x = i16(0);
  out.accel_y = i16(2);
  out.accel_z = i16(4);
  out.tilt_angle = static_cast<std::int8_t>(b[6]);
  out.tilt_status = static_cast<std::int32_t>(
      static_cast<std::uint32_t>(b[8]) | (static_cast<std::uint32_t>(b[9]) << 8) |
      (static_cast<std::uint32_t>(b[10]) << 16) | (static_cast<std::uint32_t>(b[11]) << 24));
  return true;
}

}  // namespace kp
