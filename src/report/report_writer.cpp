// The report's files: five pictures per pictured frame and one page.
#include "kp/report_writer.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "kp/frame_pictures.hpp"

namespace kp {

namespace {

// The page's legend: each class's colour and label.
std::string legend() {
  std::string s = "<p>";
  for (int k = 0; k <= static_cast<int>(ElementClass::kRobot); ++k) {
    const auto c = static_cast<ElementClass>(k);
    const Rgb col = class_colour(c);
    s += fmt::format("<span style=\"background:#{:02x}{:02x}{:02x};padding:0 6px\">{}</span> {} &nbsp; ",
                     col.r, col.g, col.b, class_label(c), class_name(c));
  }
  return s + "<span style=\"background:#ff00ff;padding:0 6px\">&nbsp;</span> no depth</p>\n";
}

// A frame's detections as a table.
std::string detection_table(const FrameResult& r) {
  std::string s =
      "<table><tr><th>class</th><th>x (mm)</th><th>y (mm)</th><th>height (mm)</th><th>track</th></tr>";
  for (const Detection& d : r.view())
    s += fmt::format("<tr><td>{}</td><td>{:.0f}</td><td>{:.0f}</td><td>{:.0f}</td><td>{}</td></tr>",
                     class_name(d.cls), d.has_field ? d.field_x_mm : d.robot_x_mm,
                     d.has_field ? d.field_y_mm : d.robot_y_mm, d.height_mm,
                     d.track_id ? fmt::format("{}", d.track_id) : "");
  return s + "</table>";
}

}  // namespace

bool ReportWriter::open(const std::string& dir, int every, std::string& error) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    error = fmt::format("--report: cannot create {}: {}", dir, ec.message());
    return false;
  }
  dir_ = dir;
  every_ = std::max(every, 1);
  rows_.clear();
  pictured_ = 0;
  return true;
}

bool ReportWriter::frame(std::uint32_t index, const std::uint16_t* raw, const Pipeline& p,
                         const FrameResult& r, std::string& error) {
  if (index % static_cast<std::uint32_t>(every_) != 0) return true;
  std::string imgs;
  for (std::size_t k = 0; k < std::size(kKinds); ++k) {
    switch (k) {  // (in the order of kKinds)
      case 0:
        draw_depth(raw, p.model(), image_);
        break;
      case 1:
        draw_mask(p, image_);
        break;
      case 2:
        draw_clusters(p, image_);
        break;
      case 3:
        draw_detections(raw, p, r, image_);
        break;
      default:
        draw_field_map(p, r, image_);
    }
    const std::string name = fmt::format("frame-{:05}-{}.png", index, kKinds[k]);
    if (!write_png(dir_ + "/" + name, image_, error)) return false;
    imgs += fmt::format("<a href=\"{0}\"><img src=\"{0}\" alt=\"{1}\" title=\"{1}\" width=\"256\"></a>\n",
                        name, kKinds[k]);
  }
  rows_ += fmt::format("<h2 id=\"f{0}\">frame {0} (device time {1})</h2>\n<div>{2}</div>\n{3}\n", index,
                       r.device_timestamp, imgs, detection_table(r));
  ++pictured_;
  return true;
}

bool ReportWriter::close(const std::string& title, std::string& error) {
  const std::string page = fmt::format(
      "<!DOCTYPE html>\n<html><head><meta "
      "charset=\"utf-8\"><title>{0}</title>\n<style>body{{font-family:sans-serif}}"
      "table{{border-collapse:collapse}}td,th{{border:1px solid #999;padding:2px "
      "6px}}img{{margin:2px}}</style>"
      "</head><body>\n<h1>{0}</h1>\n<p>{1} frames pictured: the depth, the mask, the clusters, the "
      "detections and "
      "the field from above.</p>\n{2}{3}</body></html>\n",
      title, pictured_, legend(), rows_);
  std::ofstream f(dir_ + "/index.html");
  f << page;
  if (!f.flush()) {
    error = fmt::format("--report: cannot write {}/index.html", dir_);
    return false;
  }
  return true;
}

}  // namespace kp
