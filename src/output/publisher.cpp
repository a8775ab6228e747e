// The frame publisher and its file sinks: JSON Lines, candump -L log, a summary line.
#include "kp/publisher.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <iterator>

#include "kp/json_output.hpp"

namespace kp {

bool FramePublisher::add(FrameSink& sink) {
  if (count_ == kMaxSinks) return false;
  sinks_[count_++] = &sink;
  return true;
}

bool FramePublisher::note(bool ok, const FrameSink& s) {
  if (!ok && failed_.empty()) failed_ = s.target();
  return ok;
}

bool FramePublisher::frame(const FrameResult& r, const CanFrameInfo& info, double time_s,
                           std::int64_t latency_us, std::optional<std::span<const ClusterVerdict>> verdicts) {
  const std::size_t n = encoder_.encode_frame(r, info, can_);
  const PublishedFrame f{index_, &r, {can_.data(), n}, time_s, latency_us, verdicts, info.match_time_s};
  bool ok = true;
  for (std::size_t k = 0; k < count_; ++k) ok = note(sinks_[k]->frame(f), *sinks_[k]) && ok;
  ++index_;
  return ok;
}

bool FramePublisher::match(const MatchInputs& in, double time_s) {
  const kp_can_frame m = encoder_.encode_match(match_message(in));
  bool ok = true;
  for (std::size_t k = 0; k < count_; ++k) ok = note(sinks_[k]->status(m, time_s), *sinks_[k]) && ok;
  return ok;
}

bool FramePublisher::status(const StatusInputs& in, double time_s) {
  const kp_can_frame st = encoder_.encode_status(status_message(in));
  bool ok = true;
  for (std::size_t k = 0; k < count_; ++k) ok = note(sinks_[k]->status(st, time_s), *sinks_[k]) && ok;
  return ok;
}

bool FramePublisher::unreadable(std::uint32_t device_timestamp, std::string_view error) {
  bool ok = true;
  for (std::size_t k = 0; k < count_; ++k)
    ok = note(sinks_[k]->unreadable(index_, device_timestamp, error), *sinks_[k]) && ok;
  ++index_;
  return ok;
}

JsonLinesSink::JsonLinesSink(LineSink& out, std::string name) : out_(out), name_(std::move(name)) {
  line_.reserve(64 * 1024);
}

bool JsonLinesSink::write() {
  line_.push_back('\n');
  return out_.line({line_.data(), line_.size()});
}

bool JsonLinesSink::frame(const PublishedFrame& f) {
  line_.clear();
  append_frame_json(line_, f.index, *f.result);
  if (f.verdicts) {  // reopen the object to add every cluster's verdict
    line_.resize(line_.size() - 1);
    append_verdicts_json(line_, *f.verdicts);
    line_.push_back('}');
  }
  if (f.match_time_s >= 0.0) {  // the match clock (a board with a start cord)
    line_.resize(line_.size() - 1);
    fmt::format_to(std::back_inserter(line_), ",\"match_time_s\":{:.2f}}}", f.match_time_s);
  }
  return write();
}

bool JsonLinesSink::unreadable(std::uint32_t index, std::uint32_t device_timestamp, std::string_view error) {
  line_.clear();
  append_error_json(line_, index, device_timestamp, error);
  return write();
}

bool CandumpSink::frame(const PublishedFrame& f) {
  bool ok = true;
  for (std::size_t k = 0; k < f.can.size(); ++k)
    ok = writer_.write(f.can[k], f.time_s + 1e-6 * static_cast<double>(k + 1)) && ok;
  return ok;
}

bool CandumpSink::status(const kp_can_frame& status, double time_s) {
  return writer_.write(status, time_s);
}

bool SummarySink::frame(const PublishedFrame& f) {
  const FrameResult& r = *f.result;
  line_.clear();
  auto it = std::back_inserter(line_);
  fmt::format_to(it, "frame {}: {} detections in {} us ({} us since capture):", f.index, r.count,
                 r.timing.total_us, f.latency_us);
  for (const Detection& d : r.view()) {
    fmt::format_to(it, " {}@({:.0f},{:.0f})", class_name(d.cls), d.has_field ? d.field_x_mm : d.robot_x_mm,
                   d.has_field ? d.field_y_mm : d.robot_y_mm);
  }
  spdlog::info("{}", std::string_view(line_.data(), line_.size()));
  return true;
}

}  // namespace kp
