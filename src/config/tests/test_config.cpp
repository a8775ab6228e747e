// Unit tests of the config loader: defaults, the documented sample, and clear errors naming key and range.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>

#include "kp/config.hpp"

namespace kp {
namespace {

bool load(const std::string& text, Config& c, std::string& err) {
  return load_config_text(text, "test.toml", c, err);
}

TEST(Config, DefaultsAreThePapersValuesAndValid) {
  Config c;
  std::string err;
  EXPECT_TRUE(validate_config(c, err)) << err;
  EXPECT_EQ(c.device.depth_scale_cm, 34400.0);
  EXPECT_EQ(c.device.depth_offset_raw, 1090.0);
  EXPECT_EQ(c.device.focal_px, 560.0);
  EXPECT_EQ(c.mount.pitch_deg, 14.5);
  EXPECT_EQ(c.mount.height_mm, 255.0);
  EXPECT_EQ(c.label.join_tolerance_mm, 20.0);
  EXPECT_EQ(c.classify.min_pixels, 200);
  EXPECT_EQ(c.classify.radius_mm, 100.0);
  EXPECT_EQ(c.classify.radius_tolerance_mm, 20.0);
}

TEST(Config, TheBoardSampleIsTheGeneratedDefaultAndLoads) {
  std::ifstream in(std::string(KP_SOURCE_DIR) + "/board/default/config.toml");
  ASSERT_TRUE(in);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), default_config_toml())
      << "regenerate with: kinect-perception config > board/default/config.toml";
  Config c;
  std::string err;
  EXPECT_TRUE(load(ss.str(), c, err)) << err;
}

TEST(Config, EveryBoardConfigLoads) {
  int boards = 0;
  for (const auto& e : std::filesystem::directory_iterator(std::string(KP_SOURCE_DIR) + "/board")) {
    const auto file = e.path() / "config.toml";
    if (!std::filesystem::exists(file)) continue;
    Config c;
    std::string err;
    EXPECT_TRUE(load_config_file(file.string(), c, err)) << err;
    ++boards;
  }
  EXPECT_GE(boards, 2);
  Config pi;
  std::string err;
  ASSERT_TRUE(load_config_file(std::string(KP_SOURCE_DIR) + "/board/rpi4/config.toml", pi, err)) << err;
  EXPECT_EQ(pi.run.can_interface, "can0");
  // both real-time threads below the MCP2515's interrupt thread (50), the capture thread above the loop
  EXPECT_EQ(pi.run.fifo_priority, 40);
  EXPECT_EQ(pi.run.capture_fifo_priority, 45);
  EXPECT_FALSE(load("[run]\ncan_interface = \"can0; rm -rf /\"\n", pi, err));
  EXPECT_NE(err.find("run.can_interface must be a string"), std::string::npos) << err;
}

TEST(Config, ValuesOverrideDefaults) {
  Config c;
  std::string err;
  ASSERT_TRUE(
      load("[mount]\npitch_deg = 20\nheight_mm = 300.5\n[classify]\nfit_method = \"algebraic\"\n"
           "[[self_mask]]\nx_min_mm = 0\nx_max_mm = 100\ny_min_mm = -50\ny_max_mm = 50\nz_min_mm = 0\n"
           "z_max_mm = 400\n",
           c, err))
      << err;
  EXPECT_EQ(c.mount.pitch_deg, 20.0);
  EXPECT_EQ(c.mount.height_mm, 300.5);
  EXPECT_EQ(c.classify.fit_method, FitMethod::kAlgebraic);
  ASSERT_EQ(c.field.self_mask.size(), 1u);
  EXPECT_EQ(c.field.self_mask[0].y_min, -50.0f);
}

TEST(Config, ErrorsNameTheKeyAndTheRange) {
  Config c;
  std::string err;
  EXPECT_FALSE(load("[mount]\npitch_deg = 95\n", c, err));
  EXPECT_EQ(err, "config: mount.pitch_deg = 95 out of range [-45, 90] (deg)");
  EXPECT_FALSE(load("[mount]\npich_deg = 1\n", c, err));
  EXPECT_EQ(err, "config: unknown key mount.pich_deg");
  EXPECT_FALSE(load("[label]\nmax_clusters = 2.5\n", c, err));
  EXPECT_NE(err.find("label.max_clusters must be an integer"), std::string::npos);
  EXPECT_FALSE(load("[floor]\nenabled = 1\n", c, err));
  EXPECT_NE(err.find("floor.enabled must be true or false"), std::string::npos);
  EXPECT_FALSE(load("[classify]\nfit_method = \"dbscan\"\n", c, err));
  EXPECT_NE(err.find("classify.fit_method"), std::string::npos);
  EXPECT_FALSE(load("[classify]\npawn_max_mm = 200\n", c, err));
  EXPECT_NE(err.find("class heights must increase"), std::string::npos);
  EXPECT_FALSE(load("[mount\n", c, err));
  EXPECT_NE(err.find("test.toml:1:"), std::string::npos);
  EXPECT_FALSE(
      load("[[static_map]]\nx_min_mm = 5\nx_max_mm = 1\ny_min_mm = 0\ny_max_mm = 1\nz_min_mm = 0\n"
           "z_max_mm = 1\n",
           c, err));
  EXPECT_NE(err.find("static_map[0].x_min_mm"), std::string::npos);
  // a failed load leaves the config untouched
  EXPECT_EQ(c.mount.pitch_deg, 14.5);
}

// The station's section: its place becomes the pose and the mount (a height beyond the robot's 2000 mm), its
// heights the field filter's and the classifier's; a person must be seen taller than a robot may be.
TEST(Config, TheStationSectionBecomesThePoseTheMountAndThePersonHeight) {
  Config c;
  std::string err;
  ASSERT_TRUE(
      load("[station]\nx_mm = -300\ny_mm = 1050\nheight_mm = 2400\npitch_deg = 40\nroll_deg = 1.5\n"
           "yaw_deg = -10\nrobot_max_height_mm = 700\ntrack_centre = \"median\"\n[mount]\nyaw_deg = 30\n",
           c, err))
      << err;
  const Config p = station_pipeline_config(c);
  EXPECT_EQ(p.mount.height_mm, 2400.0);
  EXPECT_EQ(p.mount.pitch_deg, 40.0);
  EXPECT_EQ(p.mount.roll_deg, 1.5);
  EXPECT_EQ(p.mount.yaw_deg, 0.0);  // the yaw is the pose's, not the robot's mount
  EXPECT_EQ(p.field.floor_margin_mm, 50.0);
  EXPECT_EQ(p.field.max_height_mm, 2000.0);
  EXPECT_EQ(p.classify.robot_max_height_mm, 700.0);
  EXPECT_EQ(p.track.centre, TrackCentre::kMedian);
  const Pose2D pose = station_pose(c.station);
  EXPECT_FLOAT_EQ(pose.x_mm, -300.0f);
  EXPECT_FLOAT_EQ(pose.y_mm, 1050.0f);
  EXPECT_NEAR(pose.heading_rad, -10.0 * std::numbers::pi / 180.0, 1e-6);
  EXPECT_EQ(Config{}.classify.robot_max_height_mm, 2000.0);  // on the robot the rule never applies
  EXPECT_FALSE(load("[station]\nheight_mm = 3500\n", c, err));
  EXPECT_EQ(err, "config: station.height_mm = 3500 out of range [100, 3000] (mm)");
  EXPECT_FALSE(load("[station]\nrobot_max_height_mm = 2500\n", c, err));
  EXPECT_NE(err.find("station.robot_max_height_mm must be below station.max_height_mm"), std::string::npos);
}

// Mutated files: every outcome is a loaded config or a message, never a crash or a half-applied config.
TEST(Config, MutatedFilesGiveAConfigOrAMessage) {
  const std::string base = default_config_toml();
  std::mt19937 rng(9);
  int refused = 0;
  for (int k = 0; k < 300; ++k) {
    std::string text = base;
    for (int m = 0; m < 4; ++m) {
      const std::size_t at = std::uniform_int_distribution<std::size_t>(0, text.size() - 1)(rng);
      const char c = "0123456789.-=[]\"#ez \n"[std::uniform_int_distribution<int>(0, 20)(rng)];
      text[at] = c;
    }
    Config c;
    std::string err;
    if (!load(text, c, err)) {
      ++refused;
      EXPECT_FALSE(err.empty());
      EXPECT_EQ(c.mount.pitch_deg, 14.5);  // untouched
    } else {
      EXPECT_TRUE(validate_config(c, err)) << err;
    }
  }
  EXPECT_GT(refused, 100);
}

}  // namespace
}  // namespace kp
