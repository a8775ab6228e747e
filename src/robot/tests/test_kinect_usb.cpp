// The udev rules cover every Kinect v1 device the firmware knows, and nothing else.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <set>
#include <string>

#include "kp/freenect_source.hpp"

namespace kp {
namespace {

TEST(KinectUsb, TheUdevRulesListEveryKnownDeviceOnce) {
  std::ifstream in(std::string(KP_SOURCE_DIR) + "/board/common/60-kinect-perception.rules");
  ASSERT_TRUE(in) << "board/common/60-kinect-perception.rules";
  // ATTR{idProduct}=="02ae" and SYMLINK+="kinect-camera" of every rule (std::regex is avoided: GCC 12 warns
  // in its own headers under ASan)
  const auto value_after = [](const std::string& line, const std::string& key) {
    const std::size_t at = line.find(key);
    if (at == std::string::npos) return std::string();
    const std::size_t from = at + key.size(), to = line.find('"', from);
    return to == std::string::npos ? std::string() : line.substr(from, to - from);
  };
  std::multiset<std::string> in_rules;
  int gpio_rules = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    if (line.rfind("SUBSYSTEM==\"gpio\"", 0) == 0) {  // the GPIO chips, for the same group
      EXPECT_EQ(value_after(line, "GROUP=\""), "kinect") << line;
      ++gpio_rules;
      continue;
    }
    EXPECT_EQ(value_after(line, "GROUP=\""), "kinect") << line;
    EXPECT_EQ(value_after(line, "ATTR{idVendor}==\""), "045e") << line;
    std::string id = value_after(line, "ATTR{idProduct}==\"");
    const std::string part = value_after(line, "SYMLINK+=\"kinect-");
    EXPECT_EQ(id.size(), 4u) << line;
    EXPECT_FALSE(part.empty()) << line;
    id += ' ';
    id += part;
    in_rules.insert(id);
  }
  std::multiset<std::string> known;
  for (const KinectUsbId& id : kKinectUsbIds) {
    char hex[8];
    std::snprintf(hex, sizeof hex, "%04x", id.product);
    known.insert(std::string(hex) + " " + id.part);
  }
  EXPECT_EQ(in_rules, known);
  EXPECT_EQ(gpio_rules, 1);
  EXPECT_EQ(known.size(), 8u);  // libfreenect 0.5.3's two cameras, two motors and four audio ids
}

}  // namespace
}  // namespace kp
