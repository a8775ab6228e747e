// Unit tests of truth.toml reading: debris kinds and their reach, an unknown kind refused with its name.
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

}  // namespace
}  // namespace kp
