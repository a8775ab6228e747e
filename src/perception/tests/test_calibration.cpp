// Unit tests of the per-device calibration: constants recovered from synthetic samples made with the model.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <vector>

#include "kp/calibration.hpp"

namespace kp {
namespace {

// Where the firmware (nominal constants) puts the centre of a pawn really at robot (x, y), seen by a device
// with constants dev: the nearest surface point is imaged to a pixel and a raw value by the device's model,
// read back by the nominal one, and the centre is one radius behind it along the line of sight.
CalibrationSample observe(const DeviceConstants& dev, const DeviceConstants& nom, const MountConfig& m,
                          double x, double y) {
  const Eigen::Matrix3d r = mount_rotation(m);
  const Eigen::Vector3d t = mount_translation(m);
  const Eigen::Vector3d c = r.transpose() * (Eigen::Vector3d(x, y, 32.0) - t);
  const Eigen::Vector3d s = c * (1.0 - 100.0 / c.norm());  // nearest surface point, camera frame
  const double u = dev.cx_px + dev.focal_px * s.x() / -s.z(), v = dev.cy_px - dev.focal_px * s.y() / -s.z();
  const double raw = dev.depth_offset_raw - 10.0 * dev.depth_scale_cm / -s.z();
  const double d = 10.0 * nom.depth_scale_cm / (nom.depth_offset_raw - raw);
  const Eigen::Vector3d sm((u - nom.cx_px) / nom.focal_px * d, -(v - nom.cy_px) / nom.focal_px * d, -d);
  const Eigen::Vector3d cm = sm * (1.0 + 100.0 / sm.norm());
  const Eigen::Vector3d pm = r * cm + t;
  return {static_cast<float>(pm.x()), static_cast<float>(pm.y()), static_cast<float>(x),
          static_cast<float>(y)};
}

std::vector<CalibrationSample> grid(const DeviceConstants& dev, const DeviceConstants& nom,
                                    const MountConfig& m) {
  std::vector<CalibrationSample> s;
  for (double x : {800.0, 1400.0, 2000.0, 2600.0, 3000.0})
    for (double b : {-0.3, 0.0, 0.3}) s.push_back(observe(dev, nom, m, x, b * x));
  return s;
}

TEST(Calibration, RecoversOffsetScaleFocalAndPrincipalPoint) {
  const DeviceConstants nom;
  DeviceConstants dev;
  dev.depth_offset_raw += 1.3;
  dev.depth_scale_cm *= 0.992;
  dev.focal_px *= 0.996;
  dev.cx_px += 3.0;
  const MountConfig m;
  const auto samples = grid(dev, nom, m);
  const DeviceCalibration c = calibrate_device(nom, m, samples);
  ASSERT_TRUE(c.ok) << c.error;
  EXPECT_EQ(c.samples, 15);
  // (the samples keep only x and y: their heights are taken as the socket slice's, as the classifier's are,
  // so the fit is not exact when depth errors move the measured point along its ray)
  EXPECT_NEAR(c.device.depth_offset_raw, dev.depth_offset_raw, 0.2);
  EXPECT_NEAR(c.device.depth_scale_cm / dev.depth_scale_cm, 1.0, 1e-3);
  EXPECT_NEAR(c.device.focal_px / dev.focal_px, 1.0, 1e-3);
  EXPECT_NEAR(c.device.cx_px, dev.cx_px, 0.3);
  EXPECT_GT(c.range_rms_before_mm, 20.0);  // 1.3 raw and -0.8 % add up to 5 cm at 3 m
  EXPECT_LT(c.range_rms_after_mm, 2.0);
  EXPECT_LT(c.lateral_rms_after_mm, 2.0);
  // a nominal device needs no correction
  const DeviceCalibration same = calibrate_device(nom, m, grid(nom, nom, m));
  ASSERT_TRUE(same.ok);
  EXPECT_NEAR(same.device.depth_offset_raw, nom.depth_offset_raw, 0.01);
  EXPECT_NEAR(same.device.cx_px, nom.cx_px, 0.05);
}

TEST(Calibration, RefusesTooFewNearbyOrImplausibleSamples) {
  const DeviceConstants nom;
  const MountConfig m;
  auto s = grid(nom, nom, m);
  EXPECT_FALSE(calibrate_device(nom, m, std::span(s).first(2)).ok);
  std::vector<CalibrationSample> near;  // all at about the same depth
  for (const CalibrationSample& x : s)
    if (x.true_x_mm < 1000) near.push_back(x);
  const DeviceCalibration n = calibrate_device(nom, m, near);
  EXPECT_FALSE(n.ok);
  EXPECT_NE(n.error.find("1.8 times"), std::string::npos) << n.error;
  for (CalibrationSample& x : s) x.measured_x_mm += 400.0f;  // the elements are not where the file says
  const DeviceCalibration w = calibrate_device(nom, m, s);
  EXPECT_FALSE(w.ok);
  EXPECT_NE(w.error.find("implausible"), std::string::npos) << w.error;
}

}  // namespace
}  // namespace kp
