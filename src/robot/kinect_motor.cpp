// The motor device's accelerometer and LED by asynchronous libusb control transfers with a timeout: the
// capture thread never waits for the device (libfreenect's own control transfer has none).
#include "kp/kinect_motor.hpp"

#include <libusb.h>
#include <sys/time.h>

#include <chrono>

namespace kp {

namespace {
constexpr std::uint16_t kMicrosoft = 0x045e;
constexpr std::uint16_t kMotor1414 = 0x02b0;
constexpr std::uint8_t kVendorIn = 0xC0;   // vendor request, device recipient, device to host
constexpr std::uint8_t kVendorOut = 0x40;  // vendor request, device recipient, host to device
constexpr std::uint8_t kReqAccel = 0x32;
constexpr std::uint8_t kReqLed = 0x06;
constexpr int kReplyBytes = 10;

libusb_device_handle* open_first_motor(libusb_context* ctx) {
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx, &list);
  libusb_device_handle* h = nullptr;
  for (ssize_t i = 0; i < n && !h; ++i) {
    libusb_device_descriptor d{};
    if (libusb_get_device_descriptor(list[i], &d) != 0) continue;
    if (d.idVendor != kMicrosoft || d.idProduct != kMotor1414) continue;
    if (libusb_open(list[i], &h) != 0) h = nullptr;
    break;  // the first motor only, as libfreenect's index 0
  }
  if (n >= 0) libusb_free_device_list(list, 1);
  return h;
}
}  // namespace

AccelSample parse_motor_reply(const std::uint8_t* reply) {
  auto be16 = [&](int i) {
    return static_cast<std::int16_t>(static_cast<std::uint16_t>((reply[i] << 8) | reply[i + 1]));
  };
  AccelSample s;
  s.accel_x = be16(2);
  s.accel_y = be16(4);
  s.accel_z = be16(6);
  s.tilt_angle = static_cast<std::int8_t>(reply[8]);
  s.tilt_status = reply[9];
  return s;
}

bool KinectMotor::open(libusb_context* ctx) {
  close();
  ctx_ = ctx;
  handle_ = open_first_motor(ctx);
  if (!handle_) return false;
  accel_ = libusb_alloc_transfer(0);
  led_ = libusb_alloc_transfer(0);
  if (libusb_claim_interface(handle_, 0) != 0 || !accel_ || !led_) {
    close();
    return false;
  }
  libusb_fill_control_setup(accel_buf_, kVendorIn, kReqAccel, 0, 0, kReplyBytes);
  libusb_fill_control_transfer(accel_, handle_, accel_buf_, &KinectMotor::on_accel, this, kTimeoutMs);
  libusb_fill_control_transfer(led_, handle_, led_buf_, &KinectMotor::on_led, this, kTimeoutMs);
  counters_ = {};
  fresh_ = false;
  return true;
}

void KinectMotor::close() {
  if (accel_busy_) libusb_cancel_transfer(accel_);
  if (led_busy_) libusb_cancel_transfer(led_);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  while ((accel_busy_ || led_busy_) && std::chrono::steady_clock::now() < until) {
    timeval tv{0, 20000};
    libusb_handle_events_timeout_completed(ctx_, &tv, nullptr);
  }
  if (accel_busy_ || led_busy_) {
    // still in flight after a second (a wedged host controller): the transfers and the handle are left to
    // libusb, and a late callback frees its transfer without touching this object
    if (accel_busy_) accel_->user_data = nullptr;
    if (led_busy_) led_->user_data = nullptr;
    if (!accel_busy_) libusb_free_transfer(accel_);
    if (!led_busy_) libusb_free_transfer(led_);
  } else {
    libusb_free_transfer(accel_);  // (null is allowed)
    libusb_free_transfer(led_);
    if (handle_) {
      libusb_release_interface(handle_, 0);
      libusb_close(handle_);
    }
  }
  accel_ = led_ = nullptr;
  accel_busy_ = led_busy_ = false;
  handle_ = nullptr;
}

bool KinectMotor::request_accel() {
  if (!handle_) return false;
  if (accel_busy_) {
    ++counters_.busy;
    return false;
  }
  if (libusb_submit_transfer(accel_) != 0) {
    ++counters_.failures;
    return false;
  }
  accel_busy_ = true;
  return true;
}

bool KinectMotor::take_accel(AccelSample& out) {
  if (!fresh_) return false;
  fresh_ = false;
  out = latest_;
  return true;
}

void KinectMotor::set_led(std::uint16_t option) {
  if (!handle_ || led_busy_) return;
  libusb_fill_control_setup(led_buf_, kVendorOut, kReqLed, option, 0, 0);
  if (libusb_submit_transfer(led_) == 0) {
    led_busy_ = true;
    ++counters_.led_sent;
  }
}

void KinectMotor::on_accel(libusb_transfer* t) {
  auto* self = static_cast<KinectMotor*>(t->user_data);
  if (!self) {
    libusb_free_transfer(t);
    return;
  }
  self->accel_busy_ = false;
  if (t->status == LIBUSB_TRANSFER_COMPLETED && t->actual_length == kReplyBytes) {
    self->latest_ = parse_motor_reply(libusb_control_transfer_get_data(t));
    self->fresh_ = true;
    ++self->counters_.readings;
  } else if (t->status == LIBUSB_TRANSFER_TIMED_OUT) {
    ++self->counters_.timeouts;
  } else if (t->status != LIBUSB_TRANSFER_CANCELLED) {
    ++self->counters_.failures;
  }
}

void KinectMotor::on_led(libusb_transfer* t) {
  auto* self = static_cast<KinectMotor*>(t->user_data);
  if (!self) {
    libusb_free_transfer(t);
    return;
  }
  self->led_busy_ = false;
}

}  // namespace kp
