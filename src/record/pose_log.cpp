// Pose log parsing and interpolation; messages name the file and line.
#include "kp/pose_log.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <sstream>

namespace kp {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

bool parse_number(const std::string& s, double& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  while (end && (*end == ' ' || *end == '\t')) ++end;
  return end && *end == '\0' && std::isfinite(out);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> parts;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      parts.push_back(cur);
      cur.clear();
    } else if (c != ' ' || !cur.empty()) {
      cur += c;
    }
  }
  parts.push_back(cur);
  return parts;
}

}  // namespace

std::int64_t TimestampUnwrapper::unwrap(std::uint32_t ts) {
  if (have_ && ts < last_ && last_ - ts > 0x80000000u) base_ += (std::int64_t{1} << 32);
  have_ = true;
  last_ = ts;
  return base_ + ts;
}

bool parse_pose_arg(const std::string& s, Pose2D& out, std::string& error) {
  const auto p = split(s, ',');
  double v[3];
  if (p.size() != 3 || !parse_number(p[0], v[0]) || !parse_number(p[1], v[1]) || !parse_number(p[2], v[2])) {
    error = fmt::format("--pose: '{}' is not X_MM,Y_MM,HEADING_DEG", s);
    return false;
  }
  if (std::fabs(v[0]) > 10000 || std::fabs(v[1]) > 10000 || std::fabs(v[2]) > 360) {
    error = fmt::format("--pose: '{}' out of range (x, y within +-10000 mm, heading within +-360 deg)", s);
    return false;
  }
  out = {static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2] * kDegToRad)};
  return true;
}

bool PoseLog::load(const std::string& path, std::string& error) {
  std::ifstream in(path);
  if (!in) {
    error = fmt::format("pose log: cannot open {}", path);
    return false;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), path, error);
}

bool PoseLog::parse(const std::string& text, const std::string& source, std::string& error) {
  samples_.clear();
  std::istringstream in(text);
  std::string line;
  int n = 0;
  TimestampUnwrapper unwrap;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    if (n == 1 && !(line[0] >= '0' && line[0] <= '9')) continue;  // header
    const auto p = split(line, ',');
    double v[4];
    bool ok = p.size() == 4;
    for (std::size_t i = 0; ok && i < 4; ++i) ok = parse_number(p[i], v[i]);
    if (!ok || v[0] < 0 || v[0] > 4294967295.0 || v[0] != std::floor(v[0])) {
      error = fmt::format("pose log: {}:{}: expected device_timestamp,x_mm,y_mm,heading_deg, got '{}'",
                          source, n, line);
      return false;
    }
    Sample s;
    s.t = unwrap.unwrap(static_cast<std::uint32_t>(v[0]));
    if (!samples_.empty() && s.t < samples_.back().t) {
      error = fmt::format("pose log: {}:{}: timestamp goes backwards", source, n);
      return false;
    }
    s.pose = {static_cast<float>(v[1]), static_cast<float>(v[2]), static_cast<float>(v[3] * kDegToRad)};
    samples_.push_back(s);
  }
  if (samples_.empty()) {
    error = fmt::format("pose log: {}: no poses", source);
    return false;
  }
  return true;
}

std::optional<Pose2D> PoseLog::at(std::int64_t t) const {
  if (samples_.empty()) return std::nullopt;
  if (t <= samples_.front().t) return samples_.front().pose;
  if (t >= samples_.back().t) return samples_.back().pose;
  std::size_t lo = 0, hi = samples_.size() - 1;
  while (hi - lo > 1) {
    const std::size_t mid = (lo + hi) / 2;
    (samples_[mid].t <= t ? lo : hi) = mid;
  }
  const Sample& a = samples_[lo];
  const Sample& b = samples_[hi];
  const double f = b.t == a.t ? 0.0 : static_cast<double>(t - a.t) / static_cast<double>(b.t - a.t);
  double dh = b.pose.heading_rad - a.pose.heading_rad;
  dh = std::remainder(dh, 2.0 * std::numbers::pi);
  Pose2D p;
  p.x_mm = static_cast<float>(a.pose.x_mm + f * (b.pose.x_mm - a.pose.x_mm));
  p.y_mm = static_cast<float>(a.pose.y_mm + f * (b.pose.y_mm - a.pose.y_mm));
  p.heading_rad = static_cast<float>(a.pose.heading_rad + f * dh);
  return p;
}

}  // namespace kp
