// libFuzzer target: a fakenect dump (INDEX.txt and the files it lists) through DumpReader. The input is the
// index text, a NUL, then the bytes every listed file gets.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "kp/dump_reader.hpp"

namespace {

namespace fs = std::filesystem;

const fs::path& work_dir() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("kp_fuzz_dump_" + std::to_string(::getpid()));
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

void write(const fs::path& p, std::string_view bytes) {
  std::ofstream(p, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  const std::size_t nul = in.find('\0');
  const std::string_view index = in.substr(0, nul),
                         body = nul == std::string_view::npos ? "" : in.substr(nul + 1);
  const fs::path& dir = work_dir();
  for (const auto& e : fs::directory_iterator(dir)) fs::remove(e.path());
  write(dir / "INDEX.txt", index);
  // every plain file name the index lists gets the body (names with a slash are the reader's to refuse)
  std::size_t pos = 0;
  for (int lines = 0; pos < index.size() && lines < 64; ++lines) {
    std::size_t nl = index.find('\n', pos);
    if (nl == std::string_view::npos) nl = index.size();
    const std::string name(index.substr(pos, nl - pos));
    pos = nl + 1;
    if (!name.empty() && name.size() < 200 && name.find('/') == std::string::npos &&
        name.find('\0') == std::string::npos && name != "." && name != ".." && name != "INDEX.txt")
      write(dir / name, body);
  }
  kp::DumpReader reader;
  std::string error;
  if (!reader.open(dir.string(), error)) return 0;
  static std::vector<std::uint16_t> raw(640 * 480);
  for (const kp::DumpEntry& e : reader.entries()) {
    if (e.kind == kp::DumpEntry::Kind::kDepth) (void)kp::DumpReader::read_depth(e, raw.data(), error);
    kp::AccelSample a;
    if (e.kind == kp::DumpEntry::Kind::kAccel) (void)kp::DumpReader::read_accel(e, a, error);
  }
  return 0;
}
