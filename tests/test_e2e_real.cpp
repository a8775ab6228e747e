// End-to-end on real Kinect v1 frames (../shared/data/real-kinect): replay, table-top block, bugarena
// objects.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "kp/config.hpp"
#include "kp/dump_reader.hpp"
#include "kp/pipeline.hpp"
#include "kp/scene_render.hpp"

namespace kp {
namespace {

namespace fs = std::filesystem;

const std::string kReal = KP_REAL_KINECT_DIR;

Config load(const std::string& name) {
  Config c;
  std::string err;
  EXPECT_TRUE(load_config_file(std::string(KP_SOURCE_DIR) + "/tests/data/" + name, c, err)) << err;
  return c;
}

std::vector<std::uint16_t> frame(const std::string& dump) {
  DumpReader r;
  std::string err;
  std::vector<std::uint16_t> raw(kPixels);
  EXPECT_TRUE(r.open(kReal + "/" + dump, err)) << err;
  if (r.entries().empty()) return raw;
  EXPECT_TRUE(DumpReader::read_depth(r.entries()[0], raw.data(), err)) << err;
  return raw;
}

TEST(E2EReal, EveryFrameReplaysWithDefaultAndFittedSettings) {
  ASSERT_TRUE(fs::is_directory(kReal))
      << kReal << " missing: the real frames live in ../shared beside the repo";
  int dumps = 0;
  Pipeline paper{Config{}};
  Pipeline bug{load("bugarena.toml")};
  Pipeline table{load("goodies-block1.toml")};
  for (const auto& e : fs::directory_iterator(kReal)) {
    if (!e.is_directory()) continue;
    ++dumps;
    DumpReader r;
    std::string err;
    ASSERT_TRUE(r.open(e.path().string(), err)) << err;
    std::vector<std::uint16_t> raw(kPixels);
    for (const DumpEntry& d : r.entries()) {
      ASSERT_TRUE(DumpReader::read_depth(d, raw.data(), err)) << err;
      for (Pipeline* p : {&paper, &bug, &table}) {
        const FrameResult& res = p->process(raw.data(), d.device_timestamp, std::nullopt);
        EXPECT_LE(res.count, kMaxDetections);
        EXPECT_LE(res.filter.kept, res.filter.valid_depth);
      }
    }
  }
  EXPECT_EQ(dumps, 7);
}

TEST(E2EReal, GoodiesBlock1TheBlockIsOneObjectOnTheTableAndNothingElse) {
  const auto raw = frame("goodies-block1");
  Pipeline p{load("goodies-block1.toml")};
  const FrameResult& r = p.process(raw.data(), 0, std::nullopt);
  ASSERT_TRUE(r.floor.fitted) << fallback_text(r.floor.fallback);
  EXPECT_LT(r.floor.rms_mm, 3.0f);  // the table top is flat to the sensor's noise
  ASSERT_EQ(r.count, 1u);
  // every mask pixel around (420, 215) belongs to that one detection's cluster
  std::set<int> ids;
  for (int v = 195; v <= 235; ++v)
    for (int u = 395; u <= 445; ++u)
      if (p.labeler().cluster_at(u, v) >= 0) ids.insert(p.labeler().cluster_at(u, v));
  ASSERT_EQ(ids.size(), 1u);
  const Cluster& block = p.labeler().clusters()[static_cast<std::size_t>(*ids.begin())];
  EXPECT_EQ(block.pixels, r.detections[0].pixels);
  EXPECT_GT(block.min_h_mm, 0.0f);   // standing on the table top...
  EXPECT_LT(block.min_h_mm, 40.0f);  // ... from near its surface
  EXPECT_GT(block.max_h_mm, 60.0f);
}

// The Duplo block on the table, in both frames, is 140-150 mm tall and square: an obstacle at most, never a
// game element (issue: debris).
TEST(E2EReal, TheDuploBlockIsNoGameElement) {
  for (const char* dump : {"goodies-block1", "goodies-block2"}) {
    const auto raw = frame(dump);
    Pipeline p{load("goodies-block1.toml")};
    const FrameResult& r = p.process(raw.data(), 0, std::nullopt);
    EXPECT_GE(r.count, 1u) << dump;
    for (const Detection& d : r.view()) EXPECT_EQ(d.cls, ElementClass::kRobot) << dump;
  }
}

struct Bug {
  const char* dump;
  std::vector<std::pair<int, int>> objects;  // one pixel on each upright object in the middle of the image
};

TEST(E2EReal, BugarenaUprightObjectsAreSeparateClusters) {
  const std::vector<Bug> bugs = {
      {"bugarena-2012-03-23_12-55-38", {{185, 190}, {332, 195}}},
      {"bugarena-2012-03-23_13-21-48", {{185, 190}, {220, 200}, {332, 195}}},
      {"bugarena-2012-03-02_14-36-48", {{265, 170}, {380, 150}}},  // a person's two legs
      {"bugarena-2012-03-30_14-14-43", {{255, 190}, {287, 200}}},
  };
  Pipeline p{load("bugarena.toml")};
  for (const Bug& b : bugs) {
    const auto raw = frame(b.dump);
    p.process(raw.data(), 0, std::nullopt);
    std::set<int> ids;
    for (const auto& [u, v] : b.objects) {
      const int id = p.labeler().cluster_at(u, v);
      ASSERT_GE(id, 0) << b.dump << " pixel " << u << "," << v << " is not in the mask";
      EXPECT_GE(p.labeler().clusters()[static_cast<std::size_t>(id)].pixels, 200u) << b.dump;
      ids.insert(id);
    }
    EXPECT_EQ(ids.size(), b.objects.size()) << b.dump << ": objects merged";
  }
}

// Least-squares plane over the valid pixels (camera frame, paper constants), trimmed at 3 median deviations:
// the residual RMS (mm) and the share of holes outside the 8 dead columns.
std::pair<double, double> plane_rms_and_holes(const std::vector<std::uint16_t>& raw) {
  const DepthModel m(DeviceConstants{});
  std::vector<Eigen::Vector3d> pts;
  int holes = 0, counted = 0;
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth - 8; ++u) {
      ++counted;
      const std::uint16_t r = raw[static_cast<std::size_t>(v * kWidth + u)];
      if (m.depth_mm(r) <= 0.0f) {
        ++holes;
        continue;
      }
      const Vec3f p = m.camera_point(u, v, r);
      pts.emplace_back(p.x, p.y, p.z);
    }
  }
  if (pts.size() < 1000) return {0.0, 1.0};
  std::vector<char> in(pts.size(), 1);
  double rms = 0.0;
  for (int it = 0; it < 6; ++it) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    std::size_t n = 0;
    for (std::size_t k = 0; k < pts.size(); ++k)
      if (in[k]) c += pts[k], ++n;
    c /= static_cast<double>(n);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (std::size_t k = 0; k < pts.size(); ++k)
      if (in[k]) cov += (pts[k] - c) * (pts[k] - c).transpose();
    const Eigen::Vector3d normal = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
    std::vector<double> res(pts.size()), abs_in;
    for (std::size_t k = 0; k < pts.size(); ++k) {
      res[k] = (pts[k] - c).dot(normal);
      if (in[k]) abs_in.push_back(std::fabs(res[k]));
    }
    std::nth_element(abs_in.begin(), abs_in.begin() + static_cast<std::ptrdiff_t>(abs_in.size() / 2),
                     abs_in.end());
    const double limit = std::max(5.0, 3.0 * abs_in[abs_in.size() / 2]);
    double ss = 0.0;
    std::size_t nin = 0;
    for (std::size_t k = 0; k < pts.size(); ++k) {
      in[k] = std::fabs(res[k]) < limit;
      if (in[k]) ss += res[k] * res[k], ++nin;
    }
    rms = std::sqrt(ss / static_cast<double>(nin));
  }
  return {rms, static_cast<double>(holes) / counted};
}

// The simulator's sensor model against the real sensor: a plane rendered at the range and angle of
// goodies-ceiling must show about the real frame's residual and holes.
TEST(E2EReal, SimulatedPlaneMatchesTheRealCeilingFrame) {
  const auto real = frame("goodies-ceiling");
  const auto [real_rms, real_holes] = plane_rms_and_holes(real);
  // the real plane in the camera frame (offline fit): n.p = 1017 mm with n = (0.295, 0.525, -0.798); find the
  // mount whose floor normal (pointing back at the camera, -n) is that plane's
  const Eigen::Vector3d n = -Eigen::Vector3d(0.2947, 0.5250, -0.7984);
  MountConfig best;
  double best_err = 1e9;
  for (double pitch = -90; pitch <= 90; pitch += 0.25) {
    for (double roll = -180; roll <= 180; roll += 0.25) {  // a ceiling: the camera upside down over a floor
      MountConfig m;
      m.pitch_deg = pitch;
      m.roll_deg = roll;
      const double err = (mount_rotation(m).transpose() * Eigen::Vector3d::UnitZ() - n.normalized()).norm();
      if (err < best_err) best_err = err, best = m;
    }
  }
  ASSERT_LT(best_err, 0.01);
  best.height_mm = 1017.0;
  Scene s;
  s.mount = best;
  s.pose = {1500, 1050, 0};
  s.noise_sigma_raw = kKinectV1SigmaRaw;
  s.effects = kinect_v1_effects();
  std::vector<std::uint16_t> sim(kPixels);
  std::mt19937 rng(21);
  render_depth(s, sim.data(), rng);
  const auto [sim_rms, sim_holes] = plane_rms_and_holes(sim);
  std::printf("plane residual RMS: real %.2f mm, simulated %.2f mm; holes: real %.3f %%, simulated %.3f %%\n",
              real_rms, sim_rms, 100 * real_holes, 100 * sim_holes);
  EXPECT_NEAR(sim_rms, real_rms, 0.2 * real_rms);
  EXPECT_LT(sim_holes, 3.0 * real_holes + 0.0005);
  EXPECT_GT(sim_holes, 0.3 * real_holes);
}

}  // namespace
}  // namespace kp
