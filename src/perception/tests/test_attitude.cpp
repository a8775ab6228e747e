// Unit tests of stage 2a: pitch and roll from gravity and from a fitted floor, and the filter over frames.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "kp/attitude.hpp"
#include "kp/pipeline.hpp"
#include "kp/scene_render.hpp"

namespace kp {
namespace {

constexpr std::uint32_t kFrameTicks = 2000000;  // 60 MHz ticks per 30 Hz frame

MountConfig mount(double pitch, double roll) {
  MountConfig m;
  m.pitch_deg = pitch;
  m.roll_deg = roll;
  m.yaw_deg = 3.0;  // yaw does not change what gravity or the floor say
  return m;
}

// What the Kinect's accelerometer reads on a mount at rest (g; its Z is the camera's -Z).
AccelG accel_of(const MountConfig& m) {
  const Eigen::Vector3d g = mount_rotation(m).transpose() * Eigen::Vector3d(0, 0, -1);
  return {static_cast<float>(g.x()), static_cast<float>(g.y()), static_cast<float>(-g.z())};
}

TEST(Attitude, GravityGivesTheMountsPitchAndRoll) {
  for (const double pitch : {-5.0, 0.0, 14.5, 30.0}) {
    for (const double roll : {-4.0, 0.0, 2.5}) {
      const Attitude a = attitude_from_accel(accel_of(mount(pitch, roll)));
      EXPECT_NEAR(a.pitch_deg, pitch, 1e-5) << pitch << " " << roll;
      EXPECT_NEAR(a.roll_deg, roll, 1e-5) << pitch << " " << roll;
    }
  }
  // the length of the vector does not matter (counts, m/s^2, g)
  const Attitude a =
      attitude_from_gravity(819.0 * (mount_rotation(mount(10, 1)).transpose() * Eigen::Vector3d(0, 0, -1)));
  EXPECT_NEAR(a.pitch_deg, 10.0, 1e-9);
  EXPECT_NEAR(a.roll_deg, 1.0, 1e-9);
}

TEST(Attitude, TheLevelAccelerometerReadsMinusOneGOnY) {
  const AccelG a = accel_of(mount(0, 0));  // the dumps' convention: y = -819 counts cos(pitch)
  EXPECT_NEAR(a.y_g, -1.0f, 1e-6f);
  EXPECT_NEAR(a.z_g, 0.0f, 1e-6f);
  const AccelG down = accel_of(mount(90, 0));  // looking straight down: z = +1 g
  EXPECT_NEAR(down.z_g, 1.0f, 1e-6f);
  const AccelG left_up = accel_of(mount(0, 30));  // left side up: gravity towards the camera's right
  EXPECT_NEAR(left_up.x_g, 0.5f, 1e-6f);
}

// The floor as a mount aimed wrongly sees it: points of the true floor, into the aimed robot frame, and the
// least-squares plane through them.
FloorPlane floor_seen(const MountConfig& truth, const MountConfig& aimed) {
  const Eigen::Matrix3d rt = mount_rotation(truth), ra = mount_rotation(aimed);
  const Eigen::Vector3d tt = mount_translation(truth), ta = mount_translation(aimed);
  std::vector<Eigen::Vector3d> pts;
  for (double x = 500; x <= 3000; x += 250)
    for (double y = -800; y <= 800; y += 200)
      pts.emplace_back(ra * (rt.transpose() * (Eigen::Vector3d(x, y, 0) - tt)) + ta);
  Eigen::MatrixXd a(static_cast<Eigen::Index>(pts.size()), 3);
  Eigen::VectorXd z(a.rows());
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    const auto& p = pts[static_cast<std::size_t>(i)];
    a.row(i) << p.x(), p.y(), 1.0;
    z(i) = p.z();
  }
  const Eigen::Vector3d s = a.colPivHouseholderQr().solve(z);
  FloorPlane f;
  f.a = static_cast<float>(s.x());
  f.b = static_cast<float>(s.y());
  f.c_mm = static_cast<float>(s.z());
  f.fitted = true;
  return f;
}

TEST(Attitude, TheFittedFloorGivesTheTrueAttitude) {
  const MountConfig aimed = mount(14.5, 0.0);
  for (const auto& [p, r] : {std::pair{16.9, 0.0}, std::pair{12.0, 1.5}, std::pair{14.5, -2.0}}) {
    const Attitude a = attitude_from_floor(floor_seen(mount(p, r), aimed), mount_rotation(aimed));
    EXPECT_NEAR(a.pitch_deg, p, 1e-3) << p << " " << r;  // (the plane is kept in float)
    EXPECT_NEAR(a.roll_deg, r, 1e-3) << p << " " << r;
  }
  // aimed right, the level floor gives the aim back
  const Attitude same = attitude_from_floor(FloorPlane{}, mount_rotation(aimed));
  EXPECT_NEAR(same.pitch_deg, 14.5, 1e-9);
  EXPECT_NEAR(same.roll_deg, 0.0, 1e-9);
}

// The floor fits of a 3 Hz bounce of 2.4 degrees: the prior of each frame (what its floor is searched
// around) stays within a degree, where the configured mount is 2.4 degrees off.
TEST(AttitudeFilter, FloorFitsOfABounceKeepThePriorClose) {
  const MountConfig configured = mount(14.5, 0.0);
  AttitudeFilter f(AttitudeConfig{}, configured);
  double worst = 0.0, worst_fixed = 0.0;
  for (int k = 0; k < 90; ++k) {
    const double truth = 14.5 + 2.4 * std::sin(2.0 * std::numbers::pi * 3.0 * k / 30.0);
    AttitudeEstimate est;
    const Attitude aim = f.prior(kFrameTicks * static_cast<std::uint32_t>(k + 1), std::nullopt, est);
    EXPECT_EQ(est.source, AttitudeSource::kPredicted);
    if (k >= 10) worst = std::max(worst, std::fabs(aim.pitch_deg - truth));
    worst_fixed = std::max(worst_fixed, std::fabs(configured.pitch_deg - truth));
    MountConfig m = configured;
    m.pitch_deg = aim.pitch_deg;
    m.roll_deg = aim.roll_deg;
    f.correct(floor_seen(mount(truth, 0.0), m), mount_rotation(m), est);
    EXPECT_TRUE(est.floor_used);
    EXPECT_NEAR(est.fused.pitch_deg, truth, 0.05);
  }
  EXPECT_GT(worst_fixed, 2.2);     // (ten frames per period: 2.4 sin 72 degrees)
  EXPECT_LT(worst, 1.2) << worst;  // 0.91: the constant-rate prediction of a sine
}

TEST(AttitudeFilter, NoisyAccelerometerSamplesConvergeOnTheTrueMount) {
  const MountConfig truth = mount(16.0, 1.0);
  AttitudeFilter f(AttitudeConfig{}, mount(14.5, 0.0));
  std::mt19937 rng(5);
  std::normal_distribution<float> noise(0.0f, 8.0f / 819.0f);  // 8 counts per axis
  AttitudeEstimate est;
  double sum_p = 0, sum_r = 0;
  for (int k = 0; k < 120; ++k) {
    AccelG a = accel_of(truth);
    a.x_g += noise(rng);
    a.y_g += noise(rng);
    a.z_g += noise(rng);
    const Attitude aim = f.prior(kFrameTicks * static_cast<std::uint32_t>(k + 1), a, est);
    EXPECT_EQ(est.accel_use, AccelUse::kUsed);
    EXPECT_EQ(est.source, AttitudeSource::kAccel);
    if (k >= 60) sum_p += aim.pitch_deg, sum_r += aim.roll_deg;
  }
  EXPECT_NEAR(sum_p / 60, 16.0, 0.2);
  EXPECT_NEAR(sum_r / 60, 1.0, 0.2);
}

TEST(AttitudeFilter, ZerosShocksAndTheModesAreReported) {
  const MountConfig configured = mount(14.5, 0.0);
  AttitudeFilter fused(AttitudeConfig{}, configured);
  AttitudeEstimate est;
  Attitude a = fused.prior(kFrameTicks, AccelG{}, est);  // a Kinect 1473: all zero
  EXPECT_EQ(est.accel_use, AccelUse::kZero);
  EXPECT_EQ(est.source, AttitudeSource::kPredicted);
  EXPECT_DOUBLE_EQ(a.pitch_deg, 14.5);
  AccelG shock = accel_of(mount(20, 0));
  shock.y_g *= 1.5f;  // half a g more than gravity: a bump, not the attitude
  a = fused.prior(2 * kFrameTicks, shock, est);
  EXPECT_EQ(est.accel_use, AccelUse::kRejected);
  EXPECT_NEAR(a.pitch_deg, 14.5, 1e-9);

  AttitudeConfig c;
  c.mode = AttitudeMode::kFixed;
  AttitudeFilter fixed(c, configured);
  a = fixed.prior(kFrameTicks, accel_of(mount(20, 2)), est);
  EXPECT_EQ(est.source, AttitudeSource::kConfigured);
  EXPECT_DOUBLE_EQ(a.pitch_deg, 14.5);
  EXPECT_NEAR(est.accel.pitch_deg, 20.0, 1e-5);  // reported, not used
  fixed.correct(floor_seen(mount(16, 0), configured), mount_rotation(configured), est);
  EXPECT_FALSE(est.floor_used);

  c.mode = AttitudeMode::kFloor;
  AttitudeFilter floor_only(c, configured);
  a = floor_only.prior(kFrameTicks, accel_of(mount(20, 2)), est);
  EXPECT_EQ(est.accel_use, AccelUse::kRejected);
  EXPECT_DOUBLE_EQ(a.pitch_deg, 14.5);
}

TEST(AttitudeFilter, StaysWithinItsBoundsAndStartsAgainAfterAGap) {
  const MountConfig configured = mount(14.5, 0.0);
  AttitudeFilter f(AttitudeConfig{}, configured);
  AttitudeEstimate est;
  Attitude a;
  for (int k = 0; k < 30; ++k)
    a = f.prior(kFrameTicks * static_cast<std::uint32_t>(k + 1), accel_of(mount(40, 0)), est);
  EXPECT_DOUBLE_EQ(a.pitch_deg, 14.5 + AttitudeConfig{}.max_deviation_deg);
  a = f.prior(kFrameTicks * 31 + 60000000u, std::nullopt, est);  // one second later: the configured mount
  EXPECT_DOUBLE_EQ(a.pitch_deg, 14.5);
}

// A rendered field with two pawns, the mount as configured.
class AttitudePipeline : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_.pose = {1500, 300, 1.5707963f};
    add_element(scene_, ElementClass::kPawn, 1500, 1300);
    add_element(scene_, ElementClass::kPawn, 1300, 2000);
    std::mt19937 rng(4);
    render_depth(scene_, raw_.data(), rng);
  }
  Scene scene_;
  std::vector<std::uint16_t> raw_ = std::vector<std::uint16_t>(kPixels);
};

// The whole pipeline on a frame pitched 2.4 degrees beyond its configured mount: the configured mount's floor
// fit falls back, the accelerometer's sample lets it fit.
TEST(AttitudeFilter, TheAccelerometerLetsTheFloorFitPastItsTiltLimit) {
  Scene s;
  s.pose = {1500, 300, 1.5707963f};
  s.mount.pitch_deg = 14.5 + 2.4;
  std::vector<std::uint16_t> raw(kPixels);
  std::mt19937 rng(3);
  render_depth(s, raw.data(), rng);
  PipelineConfig cfg;
  cfg.attitude.mode = AttitudeMode::kFixed;
  Pipeline fixed(cfg);
  const FrameResult& rf = fixed.process(raw.data(), kFrameTicks, std::nullopt, accel_of(s.mount));
  EXPECT_FALSE(rf.floor.fitted);
  EXPECT_EQ(rf.floor.fallback, FloorFallback::kTiltedTooFar);
  cfg.attitude.mode = AttitudeMode::kFused;
  Pipeline fused(cfg);
  const FrameResult& r = fused.process(raw.data(), kFrameTicks, std::nullopt, accel_of(s.mount));
  ASSERT_TRUE(r.floor.fitted) << fallback_text(r.floor.fallback);
  EXPECT_EQ(r.attitude.accel_use, AccelUse::kUsed);
  EXPECT_NEAR(r.attitude.fused.pitch_deg, 16.9, 0.1);
  EXPECT_NEAR(r.attitude.fused.roll_deg, 0.0, 0.1);
}

// A mount where it is configured, a noisy accelerometer: the rays are aimed once, at the floor's attitude,
// and then stay (the floor fit takes out what is left), so a standing robot sees what the fixed mount sees.
TEST_F(AttitudePipeline, ASteadyMountKeepsOneAim) {
  PipelineConfig fixed_cfg;
  fixed_cfg.attitude.mode = AttitudeMode::kFixed;
  Pipeline fixed(fixed_cfg), fused{PipelineConfig{}};
  std::mt19937 rng(9);
  std::normal_distribution<float> noise(0.0f, 8.0f / 819.0f);
  Attitude first;
  for (int k = 0; k < 10; ++k) {
    AccelG a = accel_of(scene_.mount);
    a.x_g += noise(rng);
    a.y_g += noise(rng);
    a.z_g += noise(rng);
    const auto ts = kFrameTicks * static_cast<std::uint32_t>(k + 1);
    const FrameResult& rf = fixed.process(raw_.data(), ts, std::nullopt, a);
    const FrameResult& r =
        fused.process(raw_.data(), ts, std::nullopt, a);  // (each pipeline owns its result)
    if (k == 0) first = r.attitude.aimed;
    EXPECT_EQ(r.attitude.aimed.pitch_deg, first.pitch_deg) << k;
    EXPECT_EQ(r.attitude.aimed.roll_deg, first.roll_deg) << k;
    EXPECT_NEAR(r.attitude.aimed.pitch_deg, 14.5, 0.1) << k;
    EXPECT_NEAR(r.attitude.aimed.roll_deg, 0.0, 0.1) << k;
    EXPECT_EQ(r.attitude.accel_use, AccelUse::kUsed) << k;
    EXPECT_TRUE(r.floor.fitted);
    ASSERT_EQ(r.count, 2u) << k;
    ASSERT_EQ(rf.count, 2u) << k;
    for (std::size_t i = 0; i < r.count; ++i) {
      EXPECT_EQ(r.detections[i].cls, rf.detections[i].cls);
      EXPECT_NEAR(r.detections[i].robot_x_mm, rf.detections[i].robot_x_mm, 1.0);
      EXPECT_NEAR(r.detections[i].robot_y_mm, rf.detections[i].robot_y_mm, 1.0);
      EXPECT_NEAR(r.detections[i].height_mm, rf.detections[i].height_mm, 1.0);
    }
  }
}

}  // namespace
}  // namespace kp
