// libfreenect 0.5.3 behind DepthDriver: the first Kinect's 11-bit depth stream; its accelerometer and LED on
// our own motor transfers, on the libusb context libfreenect runs.
#include <libfreenect.h>
#include <libusb.h>
#include <sys/time.h>

#include <string_view>

#include "kp/depth_driver.hpp"
#include "kp/dump_reader.hpp"
#include "kp/freenect_source.hpp"

namespace kp {

namespace {

freenect_context* ctx_of(void* p) {
  return static_cast<freenect_context*>(p);
}
freenect_device* dev_of(void* p) {
  return static_cast<freenect_device*>(p);
}

}  // namespace

bool FreenectDriver::open(std::uint16_t* buffer, FrameCallback on_frame, void* user, bool& present) {
  close();
  on_frame_ = on_frame;
  user_ = user;
  present = false;
  // Live, the libusb context is ours and libfreenect runs its events: the motor's transfers complete inside
  // events(). libfreenect gets the camera only (its motor calls block without a timeout).
  libusb_context* usb = nullptr;
  if (!FreenectSource::replaying_dump() && libusb_init(&usb) == 0) usb_ = usb;
  freenect_context* ctx = nullptr;
  if (freenect_init(&ctx, static_cast<freenect_usb_context*>(usb_)) < 0) return false;
  ctx_ = ctx;
  freenect_set_log_level(ctx, FREENECT_LOG_ERROR);
  freenect_select_subdevices(ctx, FREENECT_DEVICE_CAMERA);
  present = freenect_num_devices(ctx) > 0;
  freenect_device* dev = nullptr;
  if (!present || freenect_open_device(ctx, &dev, 0) < 0) return false;
  if (usb_) motor_.open(usb);  // none on a 1473 or a Kinect for Windows: no accelerometer
  dev_ = dev;
  freenect_set_user(dev, this);
  freenect_set_depth_callback(dev, [](freenect_device* d, void* /*buffer*/, std::uint32_t ts) {
    auto* self = static_cast<FreenectDriver*>(freenect_get_user(d));
    self->on_frame_(self->user_, ts);
  });
  const freenect_frame_mode mode = freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_11BIT);
  streaming_ = mode.is_valid && freenect_set_depth_mode(dev, mode) >= 0 &&
               freenect_set_depth_buffer(dev, buffer) >= 0 && freenect_start_depth(dev) >= 0;
  return streaming_;
}

void FreenectDriver::set_buffer(std::uint16_t* buffer) {
  freenect_set_depth_buffer(dev_of(dev_), buffer);
}

int FreenectDriver::events(std::int64_t timeout_us) {
  timeval tv{static_cast<time_t>(timeout_us / 1000000), static_cast<suseconds_t>(timeout_us % 1000000)};
  return freenect_process_events_timeout(ctx_of(ctx_), &tv);
}

void FreenectDriver::request_accel() {
  motor_.request_accel();
}

bool FreenectDriver::accel(AccelReading& out) {
  AccelSample counts;
  if (motor_.is_open()) {
    if (!motor_.take_accel(counts)) return false;
  } else {
    // fakenect's state: the dump's last `a-` file, as its events call read it
    const freenect_raw_tilt_state* s = dev_ && !usb_ ? freenect_get_tilt_state(dev_of(dev_)) : nullptr;
    if (!s) return false;
    counts.accel_x = s->accelerometer_x;
    counts.accel_y = s->accelerometer_y;
    counts.accel_z = s->accelerometer_z;
  }
  out.zero = counts.all_zero();
  out.g = counts.in_g();
  return true;
}

void FreenectDriver::led(bool blink) {
  motor_.set_led(blink ? LED_BLINK_GREEN : LED_GREEN);
}

void FreenectDriver::close() {
  if (streaming_) freenect_stop_depth(dev_of(dev_));
  motor_.close();  // (its last transfers complete in the context's events, before libfreenect lets go of it)
  if (dev_) freenect_close_device(dev_of(dev_));
  if (ctx_) freenect_shutdown(ctx_of(ctx_));
  if (usb_) libusb_exit(static_cast<libusb_context*>(usb_));
  streaming_ = false;
  dev_ = ctx_ = usb_ = nullptr;
}

bool FreenectDriver::reset_usb() {
  libusb_context* ctx = nullptr;
  if (libusb_init(&ctx) != 0) return false;
  bool done = false;
  for (const KinectUsbId& id : kKinectUsbIds) {
    if (std::string_view(id.part) != "camera") continue;
    if (libusb_device_handle* h = libusb_open_device_with_vid_pid(ctx, 0x045e, id.product)) {
      done = libusb_reset_device(h) == 0 || done;
      libusb_close(h);
    }
  }
  libusb_exit(ctx);
  return done;
}

}  // namespace kp
