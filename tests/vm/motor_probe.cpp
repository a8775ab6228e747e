// Drives kp::KinectMotor against the guest's emulated motor as the capture thread does: a reading requested
// every 33 ms, the libusb context's events handled in calls of 10 ms, each completed reading taken. The motor
// stops answering from HANG_FROM to HANG_TO seconds (the probe creates and removes HANG_FLAG). Prints one
// JSON line: the readings and timeouts in each phase, the last reading, and how long the calls took. usage:
// kp_motor_probe SECONDS HANG_FROM HANG_TO HANG_FLAG
#include <libusb.h>
#include <sys/time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <vector>

#include "kp/kinect_motor.hpp"

namespace {

double now_s(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The q-quantile of v (ms).
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return -1.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

struct Phase {  // what happened in one phase (before, during, after the hang)
  unsigned readings = 0, timeouts = 0, failures = 0, busy = 0, requests = 0;
  std::vector<double> events_ms;  // each events call's duration (10 ms asked)
  double max_request_ms = 0.0;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: kp_motor_probe SECONDS HANG_FROM HANG_TO HANG_FLAG\n");
    return 2;
  }
  const double seconds = std::atof(argv[1]), hang_from = std::atof(argv[2]), hang_to = std::atof(argv[3]);
  const char* flag = argv[4];
  libusb_context* ctx = nullptr;
  if (libusb_init(&ctx) != 0) {
    std::printf("{\"error\": \"libusb_init\"}\n");
    return 1;
  }
  kp::KinectMotor motor;
  if (!motor.open(ctx)) {
    std::printf("{\"error\": \"no motor device\"}\n");
    return 1;
  }
  motor.set_led(4);  // LED_BLINK_GREEN
  const auto t0 = std::chrono::steady_clock::now();
  Phase phases[3];
  kp::AccelSample last;
  kp::MotorCounters seen;
  double next_poll = 0.0;
  bool hung = false;
  for (double t = 0.0; t < seconds; t = now_s(t0)) {
    const int ph = t < hang_from ? 0 : (t < hang_to ? 1 : 2);
    if (ph == 1 && !hung) std::ofstream(flag).put('1');
    if (ph == 2 && hung) std::remove(flag);
    hung = ph == 1;
    Phase& p = phases[ph];
    if (t >= next_poll) {
      next_poll += 1.0 / 30.0;
      const double a = now_s(t0);
      motor.request_accel();
      ++p.requests;
      p.max_request_ms = std::max(p.max_request_ms, (now_s(t0) - a) * 1e3);
    }
    const double e = now_s(t0);
    timeval tv{0, 10000};
    libusb_handle_events_timeout_completed(ctx, &tv, nullptr);
    p.events_ms.push_back((now_s(t0) - e) * 1e3);
    if (motor.take_accel(last)) ++p.readings;
    const kp::MotorCounters c = motor.counters();
    p.timeouts += static_cast<unsigned>(c.timeouts - seen.timeouts);
    p.failures += static_cast<unsigned>(c.failures - seen.failures);
    p.busy += static_cast<unsigned>(c.busy - seen.busy);
    seen = c;
  }
  std::remove(flag);
  motor.set_led(1);               // LED_GREEN
  for (int i = 0; i < 20; ++i) {  // the LED request's completion
    timeval tv{0, 10000};
    libusb_handle_events_timeout_completed(ctx, &tv, nullptr);
  }
  std::printf("{\"phases\": [");
  for (int i = 0; i < 3; ++i) {
    const Phase& p = phases[i];
    std::printf(
        "%s{\"requests\": %u, \"readings\": %u, \"timeouts\": %u, \"failures\": %u, \"busy\": %u, "
        "\"events_calls\": %zu, \"events_p50_ms\": %.2f, \"events_p90_ms\": %.2f, \"events_max_ms\": %.2f, "
        "\"request_max_ms\": %.3f}",
        i ? ", " : "", p.requests, p.readings, p.timeouts, p.failures, p.busy, p.events_ms.size(),
        quantile(p.events_ms, 0.5), quantile(p.events_ms, 0.9), quantile(p.events_ms, 1.0), p.max_request_ms);
  }
  std::printf("], \"last\": [%d, %d, %d, %d], \"led_sent\": %llu}\n", last.accel_x, last.accel_y,
              last.accel_z, last.tilt_angle, static_cast<unsigned long long>(motor.counters().led_sent));
  motor.close();
  libusb_exit(ctx);
  return 0;
}
