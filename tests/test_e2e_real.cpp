// End-to-end on real Kinect v1 frames (../shared/data/real-kinect): replay, table-top block, bugarena
// objects.
#include <gtest/gtest.h>

#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "kp/config.hpp"
#include "kp/dump_reader.hpp"
#include "kp/pipeline.hpp"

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
  ASSERT_TRUE(r.floor.fitted) << r.floor.fallback_reason;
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

}  // namespace
}  // namespace kp
