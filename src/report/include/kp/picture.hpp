// RGB pictures for the reports: a fixed-size image, the few drawing primitives the reports use, a tiny font
// for class labels, and PNG files written with libpng.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace kp {

/// A colour (8 bits per channel).
struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb&) const = default;
};

/// An 8-bit RGB image, row after row; drawing outside it is clipped.
struct RgbImage {
  int width = 0, height = 0;  ///< (px)
  std::vector<std::uint8_t> rgb;

  RgbImage() = default;
  RgbImage(int w, int h, Rgb fill = {});
  /// Resizes to w x h (keeping the buffer when it is large enough) and fills it.
  void reset(int w, int h, Rgb c = {});
  void fill(Rgb c);
  void set(int x, int y, Rgb c);
  Rgb at(int x, int y) const;
  bool inside(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
};

/// A box of pixels, corners included (px).
struct PixelBox {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

/// A line from (x0, y0) to (x1, y1), thickness 1 (px).
void draw_line(RgbImage& im, int x0, int y0, int x1, int y1, Rgb c);
/// A rectangle's outline, `thick` pixels wide inward (px).
void draw_rect(RgbImage& im, const PixelBox& b, Rgb c, int thick = 1);
/// A filled rectangle (px).
void fill_rect(RgbImage& im, const PixelBox& b, Rgb c);
/// A circle's outline, or a disc (px).
void draw_circle(RgbImage& im, double cx, double cy, double r, Rgb c, bool filled = false);
/// Text in a 5 x 7 font scaled by `scale`, its top left at (x, y): upper-case letters, digits, space and
/// ".-+_"; other characters are drawn as a box.
void draw_text(RgbImage& im, int x, int y, std::string_view text, Rgb c, int scale = 1);

/// Writes a PNG file (libpng); false with a message.
bool write_png(const std::string& path, const RgbImage& im, std::string& error);
/// Reads a PNG file as 8-bit RGB (libpng); false with a message (for the tests and tools).
bool read_png(const std::string& path, RgbImage& out, std::string& error);

}  // namespace kp
