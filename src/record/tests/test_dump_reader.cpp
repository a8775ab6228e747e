// Unit tests of the dump reader: a written dump reads back; every kind of corruption is named, not crashed
// on.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "kp/dump_reader.hpp"
#include "kp/dump_writer.hpp"
#include "kp/types.hpp"

namespace kp {
namespace {

namespace fs = std::filesystem;

class DumpTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("kp_dump_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    DumpWriter w;
    std::string err;
    ASSERT_TRUE(w.open(dir_.string(), err)) << err;
    std::vector<std::uint16_t> raw(kPixels);
    for (int i = 0; i < kPixels; ++i) raw[static_cast<std::size_t>(i)] = static_cast<std::uint16_t>(i % 2048);
    ASSERT_TRUE(w.write_depth(raw.data(), 1700000000.0, 2000000, err)) << err;
    AccelSample a;
    a.accel_y = -800;
    a.accel_z = 150;
    a.tilt_status = 4;
    ASSERT_TRUE(w.write_accel(a, 1700000000.001, 2000000, err)) << err;
    ASSERT_TRUE(w.write_depth(raw.data(), 1700000000.033, 4000000, err)) << err;
    ASSERT_TRUE(w.close(err)) << err;
  }
  void TearDown() override { fs::remove_all(dir_); }
  void write_index(const std::string& text) { std::ofstream(dir_ / "INDEX.txt", std::ios::binary) << text; }
  std::string first_depth() const { return "d-1700000000.000000-2000000.pgm"; }
  fs::path dir_;
};

TEST_F(DumpTest, WrittenDumpReadsBack) {
  DumpReader r;
  std::string err;
  ASSERT_TRUE(r.open(dir_.string(), err)) << err;
  ASSERT_EQ(r.entries().size(), 3u);
  EXPECT_EQ(r.depth_count(), 2u);
  EXPECT_EQ(r.entries()[0].device_timestamp, 2000000u);
  EXPECT_NEAR(r.entries()[2].host_time_s, 1700000000.033, 1e-6);
  std::vector<std::uint16_t> raw(kPixels);
  ASSERT_TRUE(DumpReader::read_depth(r.entries()[0], raw.data(), err)) << err;
  EXPECT_EQ(raw[1000], 1000);
  EXPECT_EQ(raw[2047], 2047);
  AccelSample a;
  ASSERT_TRUE(DumpReader::read_accel(r.entries()[1], a, err)) << err;
  EXPECT_EQ(a.accel_y, -800);
  EXPECT_EQ(a.accel_z, 150);
  EXPECT_EQ(a.tilt_status, 4);
  EXPECT_FALSE(a.all_zero());
}

TEST_F(DumpTest, EachDepthFrameGetsTheAccelerometerLineBesideIt) {
  DumpReader r;
  std::string err;
  ASSERT_TRUE(r.open(dir_.string(), err)) << err;  // d a d: the a- line after the first frame is its sample
  ASSERT_NE(r.accel_for(0), nullptr);
  EXPECT_EQ(r.accel_for(0), &r.entries()[1]);
  EXPECT_EQ(r.accel_for(2), &r.entries()[1]);  // none after the last frame: the one since the frame before
  std::optional<AccelG> g;
  ASSERT_TRUE(r.read_accel_for(0, g, err)) << err;
  ASSERT_TRUE(g.has_value());
  EXPECT_FLOAT_EQ(g->y_g, -800.0f / 819.0f);
  EXPECT_FLOAT_EQ(g->z_g, 150.0f / 819.0f);
  EXPECT_FLOAT_EQ(g->x_g, 0.0f);
  // a d d: the first frame has the sample before it, the second none
  const std::string accel = r.entries()[1].name, d2 = r.entries()[2].name;
  write_index(accel + "\n" + first_depth() + "\n" + d2 + "\n");
  ASSERT_TRUE(r.open(dir_.string(), err)) << err;
  EXPECT_EQ(r.accel_for(1), &r.entries()[0]);
  EXPECT_EQ(r.accel_for(2), nullptr);
  ASSERT_TRUE(r.read_accel_for(2, g, err)) << err;
  EXPECT_FALSE(g.has_value());
  EXPECT_EQ(r.accel_for(0), nullptr);  // (not a depth entry)
}

TEST_F(DumpTest, IndexProblemsNameTheLine) {
  DumpReader r;
  std::string err;
  write_index(first_depth() + "\r\n");
  EXPECT_FALSE(r.open(dir_.string(), err));
  EXPECT_NE(err.find("INDEX.txt:1: CR in line"), std::string::npos) << err;
  write_index(first_depth() + "\n\n" + first_depth() + "\n");
  EXPECT_FALSE(r.open(dir_.string(), err));
  EXPECT_NE(err.find("INDEX.txt:2: blank line"), std::string::npos) << err;
  write_index(first_depth() + "\nd-1700000000.5-77.pgm\n");
  EXPECT_FALSE(r.open(dir_.string(), err));
  EXPECT_NE(err.find("INDEX.txt:2: listed file"), std::string::npos) << err;
  write_index("../etc/passwd\n");
  EXPECT_FALSE(r.open(dir_.string(), err));
  EXPECT_NE(err.find("INDEX.txt:1: '../etc/passwd' is not a fakenect file name"), std::string::npos) << err;
  write_index("");
  EXPECT_FALSE(r.open(dir_.string(), err));
  EXPECT_NE(err.find("is empty"), std::string::npos);
  EXPECT_FALSE(r.open((dir_ / "nope").string(), err));
  EXPECT_NE(err.find("is not a directory"), std::string::npos);
}

// A recording cut short: the dump opens, its complete frames read, and the short one is refused when read,
// with its size.
TEST_F(DumpTest, ATruncatedFileIsRefusedWhenReadAndTheOthersStillRead) {
  fs::resize_file(dir_ / first_depth(), 1000);
  DumpReader r;
  std::string err;
  ASSERT_TRUE(r.open(dir_.string(), err)) << err;
  std::vector<std::uint16_t> raw(kPixels);
  EXPECT_FALSE(DumpReader::read_depth(r.entries()[0], raw.data(), err));
  EXPECT_NE(err.find(first_depth() + " is 1000 bytes, a depth file has 614417"), std::string::npos) << err;
  EXPECT_NE(err.find("cut short"), std::string::npos) << err;
  EXPECT_TRUE(DumpReader::read_depth(r.entries()[2], raw.data(), err)) << err;
  fs::resize_file(dir_ / r.entries()[1].name, 5);  // the accelerometer file
  AccelSample a;
  EXPECT_FALSE(DumpReader::read_accel(r.entries()[1], a, err));
  EXPECT_NE(err.find("not the 12 bytes of an accelerometer file"), std::string::npos) << err;
}

TEST_F(DumpTest, BadHeaderAndOutOfRangeValuesAreRejectedOnRead) {
  DumpReader r;
  std::string err;
  ASSERT_TRUE(r.open(dir_.string(), err));
  std::vector<std::uint16_t> raw(kPixels);
  {
    std::fstream f(dir_ / first_depth(), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(0);
    f.write("P5 640 480 4095 \n", 17);  // same size, other header (a standard PGM tool's)
  }
  EXPECT_FALSE(DumpReader::read_depth(r.entries()[0], raw.data(), err));
  EXPECT_NE(err.find("header is not exactly"), std::string::npos) << err;
  {
    std::fstream f(dir_ / "d-1700000000.033000-4000000.pgm", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(17 + 2 * (10 * 640 + 5));
    const unsigned char big[2] = {0x00, 0x10};  // 4096, little-endian
    f.write(reinterpret_cast<const char*>(big), 2);
  }
  EXPECT_FALSE(DumpReader::read_depth(r.entries()[2], raw.data(), err));
  EXPECT_NE(err.find("pixel (5, 10) is 4096"), std::string::npos) << err;
}

TEST(DumpName, ParsesTheFakenectLayout) {
  DumpEntry e;
  ASSERT_TRUE(parse_dump_name("d-1294051357.184640-1851729096.pgm", e));
  EXPECT_EQ(e.kind, DumpEntry::Kind::kDepth);
  EXPECT_EQ(e.device_timestamp, 1851729096u);
  ASSERT_TRUE(parse_dump_name("a-1294051357.184640-1851729096.dump", e));
  EXPECT_EQ(e.kind, DumpEntry::Kind::kAccel);
  ASSERT_TRUE(parse_dump_name("r-1.5-7.ppm", e));
  EXPECT_FALSE(parse_dump_name("d-1.5-7.ppm", e));
  EXPECT_FALSE(parse_dump_name("d-1.5-99999999999.pgm", e));  // beyond 32 bits
  EXPECT_FALSE(parse_dump_name("x-1.5-7.pgm", e));
  EXPECT_FALSE(parse_dump_name("d--7.pgm", e));
}

}  // namespace
}  // namespace kp
