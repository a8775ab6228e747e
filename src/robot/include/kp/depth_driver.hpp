// The calls the capture makes of libfreenect, behind one interface: the library itself (a Kinect, or fakenect
// replaying a dump), or a scripted device in the fault tests.
#pragma once

#include <cstdint>

#include "kp/attitude.hpp"
#include "kp/kinect_motor.hpp"

namespace kp {

/// An accelerometer reading.
struct AccelReading {
  AccelG g;           ///< the three axes (g, libfreenect's 819 counts per g)
  bool zero = false;  ///< all three axes read 0 (a 1473 or Kinect for Windows without its audio firmware)
};

/// One Kinect's depth stream. Every call is made on one thread, the capture's.
class DepthDriver {
 public:
  /// Called from inside events() for each depth frame written into the buffer last given (device clock:
  /// 60 MHz ticks).
  using FrameCallback = void (*)(void* user, std::uint32_t device_timestamp);

  virtual ~DepthDriver() = default;
  /// Opens the first Kinect and starts its 640 x 480 11-bit depth stream into buffer; false if there is none
  /// or it refuses (close() then releases what was opened). present: whether a Kinect is there at all.
  virtual bool open(std::uint16_t* buffer, FrameCallback on_frame, void* user, bool& present) = 0;
  /// The next frame goes into buffer (called from inside the frame callback).
  virtual void set_buffer(std::uint16_t* buffer) = 0;
  /// Handles the device's events for up to timeout_us; below 0 once the device is gone (libfreenect returns
  /// libusb's error, e.g. LIBUSB_ERROR_NO_DEVICE), and at the end of a dump.
  virtual int events(std::int64_t timeout_us) = 0;
  /// Starts an accelerometer reading that completes inside a later events() call: an asynchronous control
  /// transfer with a timeout, nothing while one is in flight, under fakenect, or without a motor device.
  virtual void request_accel() = 0;
  /// The reading completed since the last call (under fakenect: its state, the dump's last `a-` file); false
  /// without one. Never waits.
  virtual bool accel(AccelReading& out) = 0;
  /// Whether the device has an accelerometer to poll (a Kinect 1414's motor device), and its transfers'
  /// counts.
  virtual bool has_accel() const = 0;
  virtual MotorCounters accel_counters() const = 0;
  /// The LED: blinking green (IDENTIFY) or steady green.
  virtual void led(bool blink) = 0;
  /// Stops the stream and closes the device and the library's context (also after a failed open).
  virtual void close() = 0;
  /// A USB port reset of the camera (it can answer BUSY after a crash until reset); false if none was done.
  virtual bool reset_usb() = 0;
};

/// libfreenect 0.5.3 (or fakenect, when LD_LIBRARY_PATH puts it first).
class FreenectDriver final : public DepthDriver {
 public:
  ~FreenectDriver() override { FreenectDriver::close(); }
  bool open(std::uint16_t* buffer, FrameCallback on_frame, void* user, bool& present) override;
  void set_buffer(std::uint16_t* buffer) override;
  int events(std::int64_t timeout_us) override;
  void request_accel() override;
  bool accel(AccelReading& out) override;
  bool has_accel() const override { return motor_.is_open(); }
  MotorCounters accel_counters() const override { return motor_.counters(); }
  void led(bool blink) override;
  void close() override;
  bool reset_usb() override;

 private:
  void* ctx_ = nullptr;  ///< freenect_context*
  void* dev_ = nullptr;  ///< freenect_device*
  void* usb_ = nullptr;  ///< libusb_context*, shared with libfreenect (live only)
  KinectMotor motor_;    ///< the accelerometer and the LED (live only)
  bool streaming_ = false;
  FrameCallback on_frame_ = nullptr;
  void* user_ = nullptr;
};

}  // namespace kp
