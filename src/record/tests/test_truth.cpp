// Unit tests of truth.toml reading: debris kinds and their reach, an unknown kind refused with its name, the
// objects that move in each frame.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "kp/truth.hpp"

namespace kp {
namespace {

std::string write(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / name;
  std::ofstream(path) << text;
  return path.string();
}

TEST(Truth, DebrisIsReadWithItsKindAndReach) {
  const std::string path = write("kp-truth-debris.toml", R"(set = "debris"
[[object]]
class = "pawn"
x_mm = 1000.0
y_mm = 500.0
height_mm = 50.0
[[object]]
class = "robot"
x_mm = 1500.0
y_mm = 700.0
height_mm = 120.0
debris = "box"
reach_mm = 180.5
[[object]]
class = "robot"
x_mm = 1800.0
y_mm = 900.0
height_mm = 90.0
debris = "lying_figure"
reach_mm = 140.0
)");
  Truth t;
  std::string err;
  ASSERT_TRUE(read_truth(path, t, err)) << err;
  ASSERT_EQ(t.objects.size(), 3u);
  EXPECT_EQ(t.objects[0].debris, Debris::kNone);
  EXPECT_EQ(t.objects[1].debris, Debris::kBox);
  EXPECT_FLOAT_EQ(t.objects[1].reach_mm, 180.5f);
  EXPECT_EQ(t.objects[2].debris, Debris::kFigure);
  EXPECT_EQ(debris_name(Debris::kBag), "bag");
}

TEST(Truth, AnUnknownDebrisKindIsRefusedByName) {
  const std::string path = write("kp-truth-bad.toml", R"([[object]]
class = "robot"
debris = "sofa"
)");
  Truth t;
  std::string err;
  EXPECT_FALSE(read_truth(path, t, err));
  EXPECT_NE(err.find("sofa"), std::string::npos) << err;
}

TEST(Truth, EachFrameSaysWhereTheMovingObjectsAreAndHowFastTheyGo) {
  const std::string head = R"(set = "tracking"
[[object]]
class = "robot"
x_mm = 1500.0
y_mm = 700.0
height_mm = 380.0
[[frame]]
index = 0
[[frame.object]]
index = 0
x_mm = 1510.5
y_mm = 690.0
heading_deg = 90.0
vx_mm_s = -120.0
vy_mm_s = 640.5
visible = 0.4
)";
  Truth t;
  std::string err;
  ASSERT_TRUE(read_truth(write("kp-truth-moving.toml", head), t, err)) << err;
  ASSERT_EQ(t.frames.size(), 1u);
  ASSERT_EQ(t.frames[0].objects.size(), 1u);
  const MovingTruth& m = t.frames[0].objects[0];
  EXPECT_EQ(m.index, 0);
  EXPECT_FLOAT_EQ(m.x_mm, 1510.5f);
  EXPECT_FLOAT_EQ(m.vy_mm_s, 640.5f);
  EXPECT_NEAR(m.yaw_rad, 1.5708f, 1e-4f);
  EXPECT_FLOAT_EQ(m.visible, 0.4f);
  // a frame moving an object that is not there is refused with both numbers
  std::string bad = head;
  bad.replace(bad.find("index = 0\nx_mm = 1510.5"), 9, "index = 3");
  EXPECT_FALSE(read_truth(write("kp-truth-moving-bad.toml", bad), t, err));
  EXPECT_NE(err.find("moves object 3, but there are 1 objects"), std::string::npos) << err;
}

}  // namespace
}  // namespace kp
