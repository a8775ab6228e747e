// The frame's pictures: colour maps, runs, projected outlines and the field map.
#include "kp/frame_pictures.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "kp/field_filter.hpp"
#include "kp/mount.hpp"

namespace kp {

namespace {

constexpr double kMapMmPerPx = 5.0, kMapMarginMm = 200.0;
constexpr double kFieldLengthMm = 3000.0, kFieldWidthMm = 2100.0;

// A colour from blue (t = 0) through green to red (t = 1).
Rgb ramp(double t) {
  t = std::clamp(t, 0.0, 1.0);
  const auto c = [](double v) {
    return static_cast<std::uint8_t>(std::lround(255.0 * std::clamp(v, 0.0, 1.0)));
  };
  return {c(2.0 * t - 0.5), c(1.0 - std::fabs(2.0 * t - 1.0)), c(1.5 - 2.0 * t)};
}

// A well-spread colour for cluster k.
Rgb cluster_colour(std::uint32_t k) {
  const std::uint32_t h = (k + 1) * 2654435761u;
  return {static_cast<std::uint8_t>(80 + (h >> 8) % 176), static_cast<std::uint8_t>(80 + (h >> 16) % 176),
          static_cast<std::uint8_t>(80 + (h >> 24) % 176)};
}

// How near a raw value's depth is within the model's range (1 at min_depth_mm, 0 at max_depth_mm); none for a
// hole (2047, or outside the range).
std::optional<double> nearness(const DepthModel& model, std::uint16_t raw) {
  if (raw >= 2047) return std::nullopt;
  const double d = model.depth_mm(raw);
  const DeviceConstants& c = model.constants();
  if (d < c.min_depth_mm || d > c.max_depth_mm) return std::nullopt;
  return 1.0 - (d - c.min_depth_mm) / (c.max_depth_mm - c.min_depth_mm);
}

void map_line(RgbImage& im, double x0, double y0, double x1, double y1, Rgb c) {
  double u0 = 0, v0 = 0, u1 = 0, v1 = 0;
  field_to_map(x0, y0, u0, v0);
  field_to_map(x1, y1, u1, v1);
  draw_line(im, static_cast<int>(std::lround(u0)), static_cast<int>(std::lround(v0)),
            static_cast<int>(std::lround(u1)), static_cast<int>(std::lround(v1)), c);
}

// The board: squares, start areas, walls.
void draw_board(RgbImage& im) {
  im.fill({40, 40, 40});
  for (int i = 0; i * 350.0 < kFieldLengthMm; ++i)
    for (int j = 0; j * 350.0 < kFieldWidthMm; ++j) {
      double u0 = 0, v0 = 0, u1 = 0, v1 = 0;
      field_to_map(i * 350.0, j * 350.0, u0, v0);
      field_to_map(std::min((i + 1) * 350.0, kFieldLengthMm), std::min((j + 1) * 350.0, kFieldWidthMm), u1,
                   v1);
      const Rgb c = (i + j) % 2 ? Rgb{170, 170, 170} : Rgb{205, 205, 205};
      fill_rect(
          im,
          {static_cast<int>(u0), static_cast<int>(v1), static_cast<int>(u1) - 1, static_cast<int>(v0) - 1},
          c);
    }
  for (const auto& [x0, colour] :
       {std::pair{0.0, Rgb{200, 60, 60}}, std::pair{kFieldLengthMm - 400.0, Rgb{60, 90, 200}}}) {
    double u0 = 0, v0 = 0, u1 = 0, v1 = 0;
    field_to_map(x0, kFieldWidthMm, u0, v0);
    field_to_map(x0 + 400.0, kFieldWidthMm - 400.0, u1, v1);
    fill_rect(
        im, {static_cast<int>(u0), static_cast<int>(v0), static_cast<int>(u1) - 1, static_cast<int>(v1) - 1},
        colour);
  }
  const Rgb wall{20, 20, 20};
  map_line(im, 0, 0, kFieldLengthMm, 0, wall);
  map_line(im, kFieldLengthMm, 0, kFieldLengthMm, kFieldWidthMm, wall);
  map_line(im, kFieldLengthMm, kFieldWidthMm, 0, kFieldWidthMm, wall);
  map_line(im, 0, kFieldWidthMm, 0, 0, wall);
}

}  // namespace

Rgb class_colour(ElementClass c) {
  switch (c) {
    case ElementClass::kPawn:
      return {255, 220, 0};
    case ElementClass::kTwoPawns:
      return {255, 130, 0};
    case ElementClass::kKing:
      return {0, 210, 60};
    case ElementClass::kKingOnPawn:
      return {0, 200, 210};
    case ElementClass::kKingOnTwoPawns:
      return {70, 110, 255};
    case ElementClass::kRobot:
      return {235, 30, 30};
  }
  return {255, 255, 255};
}

std::string_view class_label(ElementClass c) {
  switch (c) {
    case ElementClass::kPawn:
      return "P";
    case ElementClass::kTwoPawns:
      return "PP";
    case ElementClass::kKing:
      return "K";
    case ElementClass::kKingOnPawn:
      return "KP";
    case ElementClass::kKingOnTwoPawns:
      return "KPP";
    case ElementClass::kRobot:
      return "R";
  }
  return "?";
}

void draw_depth(const std::uint16_t* raw, const DepthModel& model, RgbImage& out) {
  out.reset(kWidth, kHeight);
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) {
      const auto n = nearness(model, raw[static_cast<std::size_t>(y) * kWidth + static_cast<std::size_t>(x)]);
      out.set(x, y, n ? ramp(*n) : kHoleColour);
    }
}

void draw_mask(const Pipeline& p, RgbImage& out) {
  out.reset(kWidth, kHeight);
  const std::uint8_t* m = p.mask();
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x)
      if (m[static_cast<std::size_t>(y) * kWidth + static_cast<std::size_t>(x)])
        out.set(x, y, {255, 255, 255});
}

void draw_clusters(const Pipeline& p, RgbImage& out) {
  out.reset(kWidth, kHeight);
  const auto clusters = p.labeler().clusters().size();
  for (const Run& run : p.labeler().runs()) {
    const Rgb c = run.label < clusters ? cluster_colour(run.label) : Rgb{90, 90, 90};
    for (int x = run.begin; x < run.end; ++x) out.set(x, run.row, c);
  }
}

std::optional<Eigen::Vector2d> project_to_image(const Pipeline& p, const FrameResult& r,
                                                const Eigen::Vector3d& q) {
  MountConfig m = p.config().mount;
  m.pitch_deg = r.attitude.aimed.pitch_deg;
  m.roll_deg = r.attitude.aimed.roll_deg;
  const Eigen::Vector3d cam = mount_rotation(m).transpose() * (q - mount_translation(m));
  const double depth = -cam.z();
  if (depth < 1.0) return std::nullopt;
  const DeviceConstants& d = p.config().device;
  double u = d.cx_px + d.focal_px * cam.x() / depth;
  const double v = d.cy_px - d.focal_px * cam.y() / depth;
  if (d.mirrored) u = kWidth - 1 - u;
  return Eigen::Vector2d(u, v);
}

void draw_detections(const std::uint16_t* raw, const Pipeline& p, const FrameResult& r, RgbImage& out) {
  out.reset(kWidth, kHeight);
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) {
      const auto n =
          nearness(p.model(), raw[static_cast<std::size_t>(y) * kWidth + static_cast<std::size_t>(x)]);
      const auto g = static_cast<std::uint8_t>(n ? 40 + 150 * *n : 0);
      out.set(x, y, {g, g, g});
    }
  for (const Detection& det : r.view()) {
    const double radius = det.cls == ElementClass::kRobot ? std::max(100.0f, det.width_mm / 2) : 100.0;
    double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
    for (int k = 0; k < 24; ++k)
      for (const double z : {0.0, static_cast<double>(det.height_mm)}) {
        const double a = 2.0 * std::numbers::pi * k / 24.0;
        const auto uv = project_to_image(
            p, r, {det.robot_x_mm + radius * std::cos(a), det.robot_y_mm + radius * std::sin(a), z});
        if (!uv) continue;
        u0 = std::min(u0, uv->x()), v0 = std::min(v0, uv->y()), u1 = std::max(u1, uv->x()),
        v1 = std::max(v1, uv->y());
      }
    if (u1 < u0) continue;
    const Rgb col = class_colour(det.cls);
    draw_rect(out, {static_cast<int>(u0), static_cast<int>(v0), static_cast<int>(u1), static_cast<int>(v1)},
              col, 2);
    draw_text(out, static_cast<int>(u0), static_cast<int>(v0) - 16, class_label(det.cls), col, 2);
  }
}

void field_to_map(double x_mm, double y_mm, double& px, double& py) {
  px = (x_mm + kMapMarginMm) / kMapMmPerPx;
  py = (kFieldWidthMm + kMapMarginMm - y_mm) / kMapMmPerPx;
}

void draw_field_map(const Pipeline& p, const FrameResult& r, RgbImage& out) {
  out.reset(static_cast<int>((kFieldLengthMm + 2 * kMapMarginMm) / kMapMmPerPx),
            static_cast<int>((kFieldWidthMm + 2 * kMapMarginMm) / kMapMmPerPx));
  draw_board(out);
  const Pose2D pose = r.pose.value_or(Pose2D{0.0f, 1050.0f, 0.0f});
  const PoseTransform tf(pose);
  const double half_view = 28.5 * std::numbers::pi / 180.0,
               yaw = p.config().mount.yaw_deg * std::numbers::pi / 180.0;
  for (const double a : {yaw - half_view, yaw + half_view}) {
    float fx = 0, fy = 0;
    tf.to_field(static_cast<float>(3500.0 * std::cos(a)), static_cast<float>(3500.0 * std::sin(a)), fx, fy);
    map_line(out, pose.x_mm, pose.y_mm, fx, fy, {255, 255, 255});
  }
  double ru = 0, rv = 0;
  field_to_map(pose.x_mm, pose.y_mm, ru, rv);
  draw_circle(out, ru, rv, 150.0 / kMapMmPerPx, {30, 30, 30}, true);
  float hx = 0, hy = 0;
  tf.to_field(200.0f, 0.0f, hx, hy);
  map_line(out, pose.x_mm, pose.y_mm, hx, hy, {255, 255, 255});
  if (!r.pose) draw_text(out, 4, 4, "NO POSE - ROBOT FRAME", {255, 255, 255});
  for (const Detection& d : r.view()) {
    float fx = d.field_x_mm, fy = d.field_y_mm;
    if (!d.has_field) tf.to_field(d.robot_x_mm, d.robot_y_mm, fx, fy);
    double u = 0, v = 0;
    field_to_map(fx, fy, u, v);
    const double radius = d.cls == ElementClass::kRobot ? std::max(100.0f, d.width_mm / 2) : 100.0;
    draw_circle(out, u, v, radius / kMapMmPerPx, class_colour(d.cls), true);
    draw_text(out, static_cast<int>(u + radius / kMapMmPerPx + 2), static_cast<int>(v - 3),
              class_label(d.cls), {0, 0, 0});
  }
}

}  // namespace kp
