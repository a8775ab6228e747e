// The udev rules cover every Kinect v1 device the firmware knows, and nothing else.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <regex>
#include <set>
#include <string>

#include "kp/freenect_source.hpp"

namespace kp {
namespace {

TEST(KinectUsb, TheUdevRulesListEveryKnownDeviceOnce) {
  std::ifstream in(std::string(KP_SOURCE_DIR) + "/board/common/60-kinect-perception.rules");
  ASSERT_TRUE(in) << "board/common/60-kinect-perception.rules";
  const std::regex rule(
      R"re(ATTR\{idVendor\}=="045e", ATTR\{idProduct\}=="([0-9a-f]{4})".*SYMLINK\+="kinect-(\w+)")re");
  std::multiset<std::string> in_rules;
  for (std::string line; std::getline(in, line);) {
    std::smatch m;
    if (line.empty() || line[0] == '#') continue;
    ASSERT_TRUE(std::regex_search(line, m, rule)) << line;
    in_rules.insert(m[1].str() + " " + m[2].str());
  }
  std::multiset<std::string> known;
  for (const KinectUsbId& id : kKinectUsbIds) {
    char hex[8];
    std::snprintf(hex, sizeof hex, "%04x", id.product);
    known.insert(std::string(hex) + " " + id.part);
  }
  EXPECT_EQ(in_rules, known);
  EXPECT_EQ(known.size(), 8u);  // libfreenect 0.5.3's two cameras, two motors and four audio ids
}

}  // namespace
}  // namespace kp
