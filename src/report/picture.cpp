// The drawing primitives, the 5 x 7 font and libpng's simplified API.
#include "kp/picture.hpp"

#include <dlfcn.h>
#include <png.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

namespace kp {

namespace {

// 5 x 7 glyphs, one row per byte (bit 4 is the leftmost column).
struct Glyph {
  char c;
  std::array<std::uint8_t, 7> rows;
};
constexpr Glyph kFont[] = {
    {'A', {0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}},
    {'B', {0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E}},
    {'C', {0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E}},
    {'D', {0x1E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1E}},
    {'E', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F}},
    {'F', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10}},
    {'G', {0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F}},
    {'H', {0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}},
    {'I', {0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E}},
    {'J', {0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C}},
    {'K', {0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11}},
    {'L', {0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F}},
    {'M', {0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11}},
    {'N', {0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11}},
    {'O', {0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}},
    {'P', {0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10}},
    {'Q', {0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D}},
    {'R', {0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11}},
    {'S', {0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E}},
    {'T', {0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04}},
    {'U', {0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}},
    {'V', {0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04}},
    {'W', {0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A}},
    {'X', {0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11}},
    {'Y', {0x11, 0x11, 0x0A, 0x04, 0x04, 0x04, 0x04}},
    {'Z', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F}},
    {'0', {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E}},
    {'1', {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E}},
    {'2', {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F}},
    {'3', {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E}},
    {'4', {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02}},
    {'5', {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E}},
    {'6', {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E}},
    {'7', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}},
    {'8', {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E}},
    {'9', {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C}},
    {' ', {0, 0, 0, 0, 0, 0, 0}},
    {'.', {0, 0, 0, 0, 0, 0x0C, 0x0C}},
    {'-', {0, 0, 0, 0x1F, 0, 0, 0}},
    {'+', {0, 0x04, 0x04, 0x1F, 0x04, 0x04, 0}},
    {'_', {0, 0, 0, 0, 0, 0, 0x1F}},
};
constexpr std::array<std::uint8_t, 7> kBox = {0x1F, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1F};

const std::array<std::uint8_t, 7>& glyph(char c) {
  const char u = (c >= 'a' && c <= 'z') ? static_cast<char>(c - 'a' + 'A') : c;
  for (const Glyph& g : kFont)
    if (g.c == u) return g.rows;
  return kBox;
}

}  // namespace

RgbImage::RgbImage(int w, int h, Rgb c) {
  reset(w, h, c);
}

void RgbImage::reset(int w, int h, Rgb c) {
  width = w;
  height = h;
  rgb.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3);
  fill(c);
}

void RgbImage::fill(Rgb c) {
  for (std::size_t i = 0; i + 2 < rgb.size(); i += 3) {
    rgb[i] = c.r;
    rgb[i + 1] = c.g;
    rgb[i + 2] = c.b;
  }
}

void RgbImage::set(int x, int y, Rgb c) {
  if (!inside(x, y)) return;
  const std::size_t i =
      (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)) * 3;
  rgb[i] = c.r;
  rgb[i + 1] = c.g;
  rgb[i + 2] = c.b;
}

Rgb RgbImage::at(int x, int y) const {
  if (!inside(x, y)) return {};
  const std::size_t i =
      (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)) * 3;
  return {rgb[i], rgb[i + 1], rgb[i + 2]};
}

void draw_line(RgbImage& im, int x0, int y0, int x1, int y1, Rgb c) {
  const int n = std::max(std::abs(x1 - x0), std::abs(y1 - y0));
  for (int k = 0; k <= n; ++k) {
    const double t = n ? static_cast<double>(k) / n : 0.0;
    im.set(static_cast<int>(std::lround(x0 + t * (x1 - x0))),
           static_cast<int>(std::lround(y0 + t * (y1 - y0))), c);
  }
}

void draw_rect(RgbImage& im, const PixelBox& b, Rgb c, int thick) {
  const auto [x0, y0, x1, y1] = b;
  for (int k = 0; k < thick; ++k) {
    draw_line(im, x0 + k, y0 + k, x1 - k, y0 + k, c);
    draw_line(im, x0 + k, y1 - k, x1 - k, y1 - k, c);
    draw_line(im, x0 + k, y0 + k, x0 + k, y1 - k, c);
    draw_line(im, x1 - k, y0 + k, x1 - k, y1 - k, c);
  }
}

void fill_rect(RgbImage& im, const PixelBox& b, Rgb c) {
  const auto [x0, y0, x1, y1] = b;
  for (int y = std::max(0, std::min(y0, y1)); y <= std::min(im.height - 1, std::max(y0, y1)); ++y)
    for (int x = std::max(0, std::min(x0, x1)); x <= std::min(im.width - 1, std::max(x0, x1)); ++x)
      im.set(x, y, c);
}

void draw_circle(RgbImage& im, double cx, double cy, double r, Rgb c, bool filled) {
  const int x0 = static_cast<int>(std::floor(cx - r - 1)), x1 = static_cast<int>(std::ceil(cx + r + 1));
  const int y0 = static_cast<int>(std::floor(cy - r - 1)), y1 = static_cast<int>(std::ceil(cy + r + 1));
  for (int y = std::max(0, y0); y <= std::min(im.height - 1, y1); ++y)
    for (int x = std::max(0, x0); x <= std::min(im.width - 1, x1); ++x) {
      const double d = std::hypot(x - cx, y - cy);
      if (filled ? d <= r : std::fabs(d - r) <= 0.6) im.set(x, y, c);
    }
}

void draw_text(RgbImage& im, int x, int y, std::string_view text, Rgb c, int scale) {
  for (std::size_t k = 0; k < text.size(); ++k) {
    const auto& rows = glyph(text[k]);
    const int gx = x + static_cast<int>(k) * 6 * scale;
    for (int row = 0; row < 7; ++row)
      for (int col = 0; col < 5; ++col)
        if (rows[static_cast<std::size_t>(row)] & (0x10 >> col))
          fill_rect(
              im,
              {gx + col * scale, y + row * scale, gx + col * scale + scale - 1, y + row * scale + scale - 1},
              c);
  }
}

// libpng, opened when a picture is first written (dlopen): the robot's package needs no libpng to run, and
// one built on Debian 12 installs on 13, where the library's package has another name (libpng16-16t64)
// but the same soname.
struct PngApi {
  decltype(&png_image_write_to_file) write = nullptr;
  decltype(&png_image_begin_read_from_file) begin_read = nullptr;
  decltype(&png_image_finish_read) finish_read = nullptr;
  decltype(&png_image_free) free = nullptr;
  std::string error;
};

const PngApi& png_api() {
  static const PngApi api = [] {
    PngApi a;
    void* lib = ::dlopen("libpng16.so.16", RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
      a.error = std::string("pictures need libpng (libpng16.so.16: the package libpng16-16): ") + ::dlerror();
      return a;
    }
    // (dlsym gives a data pointer; POSIX guarantees it converts to the function's)
    a.write = reinterpret_cast<decltype(a.write)>(::dlsym(lib, "png_image_write_to_file"));
    a.begin_read = reinterpret_cast<decltype(a.begin_read)>(::dlsym(lib, "png_image_begin_read_from_file"));
    a.finish_read = reinterpret_cast<decltype(a.finish_read)>(::dlsym(lib, "png_image_finish_read"));
    a.free = reinterpret_cast<decltype(a.free)>(::dlsym(lib, "png_image_free"));
    if (!a.write || !a.begin_read || !a.finish_read || !a.free)
      a.error = "libpng16.so.16 lacks the simplified API";
    return a;
  }();
  return api;
}

// libpng's functions, or none with the reason in error.
const PngApi* loaded_png(std::string& error) {
  const PngApi& png = png_api();
  if (png.error.empty()) return &png;
  error = png.error;
  return nullptr;
}

// A png_image as libpng's simplified API wants it before a read or a write.
png_image blank_png_image() {
  png_image p;
  std::memset(&p, 0, sizeof p);
  p.version = PNG_IMAGE_VERSION;
  return p;
}

bool write_png(const std::string& path, const RgbImage& im, std::string& error) {
  const PngApi* png = loaded_png(error);
  if (!png) return false;
  png_image p = blank_png_image();
  p.width = static_cast<png_uint_32>(im.width);
  p.height = static_cast<png_uint_32>(im.height);
  p.format = PNG_FORMAT_RGB;
  if (!png->write(&p, path.c_str(), 0, im.rgb.data(), 0, nullptr)) {
    error = "cannot write " + path + ": " + p.message;
    return false;
  }
  return true;
}

bool read_png(const std::string& path, RgbImage& out, std::string& error) {
  const PngApi* png = loaded_png(error);
  if (!png) return false;
  png_image p = blank_png_image();
  if (!png->begin_read(&p, path.c_str())) {
    error = "cannot read " + path + ": " + p.message;
    return false;
  }
  p.format = PNG_FORMAT_RGB;
  out.reset(static_cast<int>(p.width), static_cast<int>(p.height));
  if (!png->finish_read(&p, nullptr, out.rgb.data(), 0, nullptr)) {
    error = "cannot read " + path + ": " + p.message;
    png->free(&p);
    return false;
  }
  return true;
}

}  // namespace kp
