// Ground-truth files (truth.toml): what really stands on the field of a recorded or simulated dump.
#include "kp/truth.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <numbers>
#include <optional>

namespace kp {

namespace {

constexpr float kDeg = static_cast<float>(std::numbers::pi / 180.0);

// The class of a name ("pawn", ...); none for an unknown name.
std::optional<ElementClass> class_of(const std::string& name) {
  for (int k = 0; k <= static_cast<int>(ElementClass::kRobot); ++k)
    if (class_name(static_cast<ElementClass>(k)) == name) return static_cast<ElementClass>(k);
  return std::nullopt;
}

// The debris kind of a name; none for "" or an unknown name (reported by the caller).
std::optional<Debris> debris_of(const std::string& name) {
  for (const Debris d : {Debris::kNone, Debris::kBox, Debris::kBag, Debris::kFigure, Debris::kPerson})
    if (debris_name(d) == name) return d;
  return std::nullopt;
}

// The [[object]] tables; false with a message on an unknown class.
bool read_objects(const toml::table& t, const std::string& path, Truth& out, std::string& error) {
  const toml::array* arr = t["object"].as_array();
  if (!arr) return true;
  for (const toml::node& n : *arr) {
    const toml::table* o = n.as_table();
    if (!o) continue;
    const std::string cls = (*o)["class"].value_or(std::string());
    const std::optional<ElementClass> c = class_of(cls);
    if (!c) {
      error = fmt::format("{}: unknown class '{}'", path, cls);
      return false;
    }
    const std::string kind = (*o)["debris"].value_or(std::string());
    const std::optional<Debris> debris = debris_of(kind);
    if (!debris) {
      error = fmt::format("{}: unknown debris '{}'", path, kind);
      return false;
    }
    out.objects.push_back({*c, (*o)["x_mm"].value_or(0.0f), (*o)["y_mm"].value_or(0.0f),
                           (*o)["height_mm"].value_or(0.0f), (*o)["visible"].value_or(1.0f), *debris,
                           (*o)["reach_mm"].value_or(0.0f)});
  }
  return true;
}

// The [[frame]] tables of a moving robot and of the objects that move; false with a message when one names
// an object that is not there.
bool read_frames(const toml::table& t, const std::string& path, Truth& out, std::string& error) {
  const toml::array* arr = t["frame"].as_array();
  if (!arr) return true;
  for (const toml::node& n : *arr) {
    const toml::table* f = n.as_table();
    if (!f) continue;
    FrameState st;
    st.true_pose = {(*f)["true_x_mm"].value_or(0.0f), (*f)["true_y_mm"].value_or(0.0f),
                    (*f)["true_heading_deg"].value_or(0.0f) * kDeg};
    st.reported_pose = {(*f)["reported_x_mm"].value_or(0.0f), (*f)["reported_y_mm"].value_or(0.0f),
                        (*f)["reported_heading_deg"].value_or(0.0f) * kDeg};
    st.pitch_deg = (*f)["pitch_deg"].value_or(0.0);
    if (const toml::array* moving = (*f)["object"].as_array())
      for (const toml::node& m : *moving)
        if (const toml::table* o = m.as_table())
          st.objects.push_back({(*o)["index"].value_or(0), (*o)["x_mm"].value_or(0.0f),
                                (*o)["y_mm"].value_or(0.0f), (*o)["heading_deg"].value_or(0.0f) * kDeg,
                                (*o)["vx_mm_s"].value_or(0.0f), (*o)["vy_mm_s"].value_or(0.0f),
                                (*o)["visible"].value_or(1.0f)});
    for (const MovingTruth& m : st.objects) {
      if (m.index >= 0 && static_cast<std::size_t>(m.index) < out.objects.size()) continue;
      error = fmt::format("{}: frame {} moves object {}, but there are {} objects", path, out.frames.size(),
                          m.index, out.objects.size());
      return false;
    }
    out.frames.push_back(st);
  }
  return true;
}

}  // namespace

std::string_view debris_name(Debris d) {
  switch (d) {
    case Debris::kNone:
      return "";
    case Debris::kBox:
      return "box";
    case Debris::kBag:
      return "bag";
    case Debris::kFigure:
      return "lying_figure";
    case Debris::kPerson:
      return "person";
  }
  return "";
}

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
  return read_objects(t, path, out, error) && read_frames(t, path, out, error);
}

}  // namespace kp
