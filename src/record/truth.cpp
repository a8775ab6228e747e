// Ground-truth files (truth.toml): what really stands on the field of a recorded or simulated dump.
#include "kp/truth.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <numbers>

namespace kp {

namespace {
constexpr float kDeg = static_cast<float>(std::numbers::pi / 180.0);
}  // namespace

bool read_truth(const std::string& path, Truth& out, std::string& error) {
  toml::table t;
  try {
    t = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    error = fmt::format("{}:{}: {}", path, e.source().begin.line, e.description());
    return false;
  }
  out = {};
  out.set = t["set"].value_or(std::string("unnamed"));
  auto pose = [&](const char* table) {
    return Pose2D{t[table]["x_mm"].value_or(0.0f), t[table]["y_mm"].value_or(0.0f),
                  t[table]["heading_deg"].value_or(0.0f) * kDeg};
  };
  out.true_pose = pose("true_pose");
  out.reported_pose = pose("reported_pose");
  if (const toml::array* arr = t["object"].as_array()) {
    for (const toml::node& n : *arr) {
      const toml::table* o = n.as_table();
      if (!o) continue;
      const std::string cls = (*o)["class"].value_or(std::string());
      ElementClass c = ElementClass::kPawn;
      bool known = false;
      for (int k = 0; k <= static_cast<int>(ElementClass::kRobot); ++k) {
        if (class_name(static_cast<ElementClass>(k)) == cls) {
          c = static_cast<ElementClass>(k);
          known = true;
        }
      }
      if (!known) {
        error = fmt::format("{}: unknown class '{}'", path, cls);
        return false;
      }
      out.objects.push_back({c, (*o)["x_mm"].value_or(0.0f), (*o)["y_mm"].value_or(0.0f),
                             (*o)["height_mm"].value_or(0.0f), (*o)["visible"].value_or(1.0f)});
    }
  }
  if (const toml::array* arr = t["frame"].as_array()) {
    for (const toml::node& n : *arr) {
      const toml::table* f = n.as_table();
      if (!f) continue;
      FrameState st;
      st.true_pose = {(*f)["true_x_mm"].value_or(0.0f), (*f)["true_y_mm"].value_or(0.0f),
                      (*f)["true_heading_deg"].value_or(0.0f) * kDeg};
      st.reported_pose = {(*f)["reported_x_mm"].value_or(0.0f), (*f)["reported_y_mm"].value_or(0.0f),
                          (*f)["reported_heading_deg"].value_or(0.0f) * kDeg};
      st.pitch_deg = (*f)["pitch_deg"].value_or(0.0);
      out.frames.push_back(st);
    }
  }
  return true;
}

}  // namespace kp
