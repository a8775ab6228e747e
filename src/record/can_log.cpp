// candump -L log writer and parser (can-utils log format, classic CAN frames).
#include "kp/can_log.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace kp {

bool CanLogWriter::write(const kp_can_frame& f, double time_s) {
  char data[17];
  for (int i = 0; i < f.dlc && i < 8; ++i) std::snprintf(data + 2 * i, 3, "%02X", f.data[i]);
  data[2 * (f.dlc > 8 ? 8 : f.dlc)] = '\0';
  const auto secs = static_cast<long long>(time_s);
  const long long usecs = std::llround((time_s - static_cast<double>(secs)) * 1e6);
  char line[96];
  const int n = std::snprintf(line, sizeof line, "(%lld.%06lld) %s %03X#%s\n", secs + usecs / 1000000,
                              usecs % 1000000, iface_.c_str(), static_cast<unsigned>(f.id & 0x7FFu), data);
  if (n <= 0 || static_cast<std::size_t>(n) >= sizeof line)
    return false;  // (an interface name past 15 chars)
  return out_.line({line, static_cast<std::size_t>(n)});
}

namespace {
int hex(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}
}  // namespace

bool parse_can_log_line(std::string_view line, CanLogEntry& out, std::string& error) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  if (line.size() < 5 || line[0] != '(') {
    error = "expected '(' and a timestamp";
    return false;
  }
  const std::size_t close = line.find(')');
  if (close == std::string_view::npos) {
    error = "no ')' after the timestamp";
    return false;
  }
  const std::string ts(line.substr(1, close - 1));
  char* end = nullptr;
  out.time_s = std::strtod(ts.c_str(), &end);
  if (ts.empty() || *end != '\0') {
    error = fmt::format("bad timestamp '{}'", ts);
    return false;
  }
  std::string_view rest = line.substr(close + 1);
  while (!rest.empty() && rest.front() == ' ') rest.remove_prefix(1);
  const std::size_t sp = rest.find(' ');
  if (sp == std::string_view::npos || sp == 0) {
    error = "no interface name";
    return false;
  }
  out.interface_name = std::string(rest.substr(0, sp));
  rest = rest.substr(sp + 1);
  const std::size_t hash = rest.find('#');
  if (hash == std::string_view::npos || (hash != 3 && hash != 8)) {
    error = "expected ID#DATA with a 3- or 8-digit id";
    return false;
  }
  if (hash + 1 < rest.size() && rest[hash + 1] == '#') {
    error = "CAN FD frames are not part of the protocol";
    return false;
  }
  std::uint32_t id = 0;
  for (std::size_t i = 0; i < hash; ++i) {
    const int h = hex(rest[i]);
    if (h < 0) {
      error = "bad hex digit in the id";
      return false;
    }
    id = id * 16u + static_cast<std::uint32_t>(h);
  }
  std::string_view data = rest.substr(hash + 1);
  while (!data.empty() && (data.back() == ' ' || data.back() == '\t')) data.remove_suffix(1);
  if (data == "R" || (!data.empty() && data[0] == 'R')) {
    error = "remote frames are not part of the protocol";
    return false;
  }
  if (data.size() % 2 != 0 || data.size() > 16) {
    error = "data must be 0 to 8 bytes in hex";
    return false;
  }
  out.frame.id = id;
  out.frame.dlc = static_cast<std::uint8_t>(data.size() / 2);
  for (std::uint8_t& byte : out.frame.data) byte = 0;
  for (std::size_t i = 0; i < data.size(); i += 2) {
    const int a = hex(data[i]), b = hex(data[i + 1]);
    if (a < 0 || b < 0) {
      error = "bad hex digit in the data";
      return false;
    }
    out.frame.data[i / 2] = static_cast<std::uint8_t>(a * 16 + b);
  }
  return true;
}

}  // namespace kp
