// GpioLines on libgpiod 1.6 (Debian 12's v1 API, linked statically: Debian 13 has only v2).
#include "kp/gpio_lines.hpp"

#include <fmt/format.h>
#include <gpiod.h>

#include <cerrno>
#include <cstring>

namespace kp {

namespace {

constexpr const char* kConsumer = "kinect-perception";

int bias_flags(GpioBias b) {
  switch (b) {
    case GpioBias::kDisable:
      return GPIOD_LINE_REQUEST_FLAG_BIAS_DISABLE;
    case GpioBias::kPullUp:
      return GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP;
    case GpioBias::kPullDown:
      return GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_DOWN;
    case GpioBias::kAsIs:
      break;
  }
  return 0;
}

class GpiodLines final : public GpioLines {
 public:
  ~GpiodLines() override {
    for (gpiod_line* l : {cord_, team_, led_}) {
      if (!l) continue;
      gpiod_line_release(l);
      if (!chip_) gpiod_line_close_chip(l);  // found by gpiod_line_find: each has its own chip handle
    }
    if (chip_) gpiod_chip_close(chip_);
  }

  bool open(const GpioConfig& c, std::string& error) {
    if (!c.chip.empty() && !(chip_ = gpiod_chip_open_lookup(c.chip.c_str()))) {
      error = fmt::format("gpio: no chip {} ({})", c.chip, std::strerror(errno));
      return false;
    }
    const int bias = bias_flags(c.input_bias);
    return input(c.start_cord, "gpio.start_cord", c.start_cord_active_low, bias, cord_, error) &&
           input(c.team_switch, "gpio.team_switch", c.team_switch_active_low, bias, team_, error) &&
           output(c.status_led, c.status_led_active_low, error);
  }

  bool has_cord() const override { return cord_ != nullptr; }
  bool has_team() const override { return team_ != nullptr; }
  bool has_led() const override { return led_ != nullptr; }

  bool read(bool& cord_in, bool& blue) override {
    bool ok = true;
    for (auto [line, out] : {std::pair{cord_, &cord_in}, std::pair{team_, &blue}}) {
      if (!line) continue;
      const int v = gpiod_line_get_value(line);
      if (v < 0) {
        ++errors_;
        ok = false;
        continue;
      }
      *out = v == 1;
    }
    return ok;
  }

  void set_led(bool on) override {
    if (led_ && gpiod_line_set_value(led_, on ? 1 : 0) < 0) ++errors_;
  }
  unsigned errors() const override { return errors_; }

 private:
  gpiod_line* find(const std::string& name, const char* key, std::string& error) {
    gpiod_line* l = chip_ ? gpiod_chip_find_line(chip_, name.c_str()) : gpiod_line_find(name.c_str());
    if (!l)
      error = fmt::format("gpio: {} = \"{}\": no such line{}", key, name,
                          chip_ ? fmt::format(" on {}", gpiod_chip_name(chip_)) : " on any chip");
    return l;
  }
  bool input(const std::string& name, const char* key, bool active_low, int bias, gpiod_line*& out,
             std::string& error) {
    if (name.empty()) return true;
    gpiod_line* l = find(name, key, error);
    if (!l) return false;
    const int flags = bias | (active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0);
    if (gpiod_line_request_input_flags(l, kConsumer, flags) < 0) {
      error = fmt::format("gpio: {} = \"{}\": cannot request it as input ({}; used by \"{}\"?)", key, name,
                          std::strerror(errno), gpiod_line_consumer(l) ? gpiod_line_consumer(l) : "");
      if (!chip_) gpiod_line_close_chip(l);
      return false;
    }
    out = l;
    return true;
  }
  bool output(const std::string& name, bool active_low, std::string& error) {
    if (name.empty()) return true;
    gpiod_line* l = find(name, "gpio.status_led", error);
    if (!l) return false;
    if (gpiod_line_request_output_flags(l, kConsumer, active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0,
                                        0) < 0) {
      error = fmt::format("gpio: gpio.status_led = \"{}\": cannot request it as output ({})", name,
                          std::strerror(errno));
      if (!chip_) gpiod_line_close_chip(l);
      return false;
    }
    led_ = l;
    return true;
  }

  gpiod_chip* chip_ = nullptr;
  gpiod_line *cord_ = nullptr, *team_ = nullptr, *led_ = nullptr;
  unsigned errors_ = 0;
};

}  // namespace

std::unique_ptr<GpioLines> open_gpio(const GpioConfig& cfg, std::string& error) {
  auto lines = std::make_unique<GpiodLines>();
  if (!lines->open(cfg, error)) return nullptr;
  return lines;
}

}  // namespace kp
