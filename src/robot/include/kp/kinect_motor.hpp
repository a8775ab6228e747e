// The Kinect 1414's motor device (045e:02b0) on libusb: the accelerometer and the LED by asynchronous control
// transfers with a timeout, completed inside the libusb event handling that libfreenect's events call runs.
#pragma once

#include <cstdint>

#include "kp/dump_reader.hpp"

struct libusb_context;
struct libusb_device_handle;
struct libusb_transfer;

namespace kp {

/// The motor's accelerometer reply (vendor request 0x32, 10 bytes): big-endian counts of X, Y and Z at bytes
/// 2-7 (819 per g), the tilt angle at 8 (0.5 degree) and the motor's status at 9, as libfreenect reads it.
AccelSample parse_motor_reply(const std::uint8_t* reply);

/// What became of the transfers (counts since open).
struct MotorCounters {
  std::uint64_t readings = 0;  ///< accelerometer replies of the right length
  std::uint64_t timeouts = 0;  ///< transfers the device did not answer within the timeout
  std::uint64_t failures = 0;  ///< other errors: a stall, a short reply, the device gone
  std::uint64_t busy = 0;      ///< requests not sent because the last transfer was still in flight
  std::uint64_t led_sent = 0;  ///< LED requests sent
};

/// One motor device. Every call is made on one thread, the one that handles the libusb context's events.
class KinectMotor {
 public:
  /// A transfer the device has not answered in this time is cancelled and counted (ms).
  static constexpr unsigned kTimeoutMs = 100;

  KinectMotor() = default;
  KinectMotor(const KinectMotor&) = delete;
  KinectMotor& operator=(const KinectMotor&) = delete;
  ~KinectMotor() { close(); }

  /// Opens the first motor device on ctx (the one libfreenect pairs with the first camera) and claims its
  /// interface 0; false if there is none or it refuses.
  bool open(libusb_context* ctx);
  /// Cancels what is in flight, waits for it (handling the context's events, 1 s at most), and closes.
  void close();
  bool is_open() const { return handle_ != nullptr; }

  /// Starts one accelerometer reading; false (and counted as busy) while the last one is in flight.
  bool request_accel();
  /// The reading that completed since the last call, if any.
  bool take_accel(AccelSample& out);
  /// Sets the LED (libfreenect's freenect_led_options value); dropped while the last LED request is in
  /// flight.
  void set_led(std::uint16_t option);
  const MotorCounters& counters() const { return counters_; }

 private:
  static void on_accel(libusb_transfer* t);
  static void on_led(libusb_transfer* t);

  libusb_context* ctx_ = nullptr;
  libusb_device_handle* handle_ = nullptr;
  libusb_transfer* accel_ = nullptr;
  libusb_transfer* led_ = nullptr;
  bool accel_busy_ = false;
  bool led_busy_ = false;
  bool fresh_ = false;
  AccelSample latest_;
  MotorCounters counters_;
  std::uint8_t accel_buf_[8 + 10] = {};  // the control setup (8 bytes) and the reply
  std::uint8_t led_buf_[8] = {};
};

}  // namespace kp
