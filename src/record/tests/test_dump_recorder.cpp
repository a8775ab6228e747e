// The recorder: what is pushed reads back, a full queue drops and counts, a full disk leaves a valid dump,
// and a recording refuses a used directory or too little space.
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "kp/dump_reader.hpp"
#include "kp/dump_recorder.hpp"
#include "kp/types.hpp"

namespace kp {
namespace {

namespace fs = std::filesystem;

fs::path temp_dir(const char* what) {
  fs::path d = fs::temp_directory_path() / ("kp_recorder_" + std::to_string(::getpid()) + "_" + what);
  fs::remove_all(d);
  return d;
}

// Frame k's pixels: each its own pattern.
std::vector<std::uint16_t> frame(int k) {
  std::vector<std::uint16_t> raw(kPixels);
  for (int i = 0; i < kPixels; ++i)
    raw[static_cast<std::size_t>(i)] = static_cast<std::uint16_t>((i + 7 * k) % 2048);
  return raw;
}

// Every depth file of the dump read back: each is one of the pushed frames, in order (by device time).
void expect_valid_dump(const fs::path& dir, std::size_t depth_files) {
  DumpReader r;
  std::string err;
  ASSERT_TRUE(r.open(dir.string(), err)) << err;
  std::vector<std::uint16_t> raw(kPixels);
  std::size_t n = 0;
  for (const DumpEntry& e : r.entries()) {
    if (e.kind != DumpEntry::Kind::kDepth) continue;
    ASSERT_TRUE(DumpReader::read_depth(e, raw.data(), err)) << err;
    const int k = static_cast<int>(e.device_timestamp / 2000000u) - 1;
    EXPECT_EQ(raw, frame(k)) << e.path;
    ++n;
  }
  EXPECT_EQ(n, depth_files);
}

TEST(DumpRecorder, WhatIsPushedReadsBackWithItsAccelerometerSample) {
  const fs::path d = temp_dir("back");
  DumpRecorder rec(4);
  std::string err;
  ASSERT_TRUE(check_record_target(d.string(), 20, err)) << err;
  ASSERT_TRUE(rec.open(d.string(), err)) << err;
  AccelSample a;
  a.accel_y = -790;
  a.accel_z = 210;
  for (int k = 0; k < 20; ++k) {
    const std::vector<std::uint16_t> raw = frame(k);
    while (!rec.push(raw.data(), 1700000000.0 + k / 30.0, 2000000u * static_cast<unsigned>(k + 1), a))
      ::usleep(1000);  // (this test waits for room; the firmware drops instead)
  }
  ASSERT_TRUE(rec.finish(err)) << err;
  const RecorderStats s = rec.stats();
  EXPECT_EQ(s.written, 20u);
  EXPECT_EQ(s.lost, 0u);
  expect_valid_dump(d, 20);
  DumpReader r;
  ASSERT_TRUE(r.open(d.string(), err)) << err;
  std::optional<AccelG> g;
  ASSERT_TRUE(r.read_accel_for(0, g, err)) << err;
  ASSERT_TRUE(g.has_value());
  EXPECT_NEAR(g->y_g, -790.0 / 819.0, 1e-5);
  fs::remove_all(d);
}

// The writer held back (opened without it): two buffers take two frames, the other 58 are dropped and
// counted, and once it runs the dump holds the two.
TEST(DumpRecorder, AFullQueueDropsAndCountsAndTheDumpStaysValid) {
  const fs::path d = temp_dir("drop");
  DumpRecorder rec(2);
  std::string err;
  ASSERT_TRUE(rec.open(d.string(), err, false)) << err;
  int accepted = 0;
  for (int k = 0; k < 60; ++k) {
    const std::vector<std::uint16_t> raw = frame(k);
    accepted +=
        rec.push(raw.data(), 1700000000.0 + k / 30.0, 2000000u * static_cast<unsigned>(k + 1), {}) ? 1 : 0;
  }
  EXPECT_EQ(accepted, 2);
  rec.start();
  ASSERT_TRUE(rec.finish(err)) << err;
  const RecorderStats s = rec.stats();
  EXPECT_EQ(s.queued, 2u);
  EXPECT_EQ(s.dropped, 58u);
  EXPECT_EQ(s.written, 2u);
  expect_valid_dump(d, 2);
  fs::remove_all(d);
}

TEST(DumpRecorder, ARecordingRefusesAUsedDirectoryOrTooLittleSpace) {
  const fs::path d = temp_dir("refuse");
  fs::create_directories(d);
  std::ofstream(d / "x") << "x";
  std::string err;
  EXPECT_FALSE(check_record_target(d.string(), 1, err));
  EXPECT_NE(err.find("is not an empty directory"), std::string::npos) << err;
  fs::remove(d / "x");
  EXPECT_TRUE(check_record_target(d.string(), 1, err)) << err;
  EXPECT_FALSE(check_record_target(d.string(), 1ull << 40, err));  // 600 PB
  EXPECT_NE(err.find("MB free"), std::string::npos) << err;
  fs::remove_all(d);
}

// A 3 MiB tmpfs takes five frames (614 kB each): the sixth fails, the recorder stops writing, and the dump
// holds the complete frames only (no partial file, INDEX.txt naming what is there). Needs root for the mount.
TEST(DumpRecorder, AFullDiskLeavesAValidDumpOfTheCompleteFrames) {
  if (::geteuid() != 0) GTEST_SKIP() << "mounting a tmpfs needs root (CI runs as root)";
  const fs::path mnt = temp_dir("full");
  fs::create_directories(mnt);
  if (::mount("tmpfs", mnt.c_str(), "tmpfs", 0, "size=3m") != 0) {
    const int e = errno;
    fs::remove_all(mnt);
    if (e == EPERM) GTEST_SKIP() << "no mount here (a container without CAP_SYS_ADMIN)";
    FAIL() << "mount tmpfs: " << std::strerror(e);
  }
  const fs::path d = mnt / "dump";
  {
    DumpRecorder rec(16);
    std::string err;
    ASSERT_TRUE(rec.open(d.string(), err)) << err;
    for (int k = 0; k < 10; ++k) {
      const std::vector<std::uint16_t> raw = frame(k);
      while (!rec.failed() &&
             !rec.push(raw.data(), 1700000000.0 + k / 30.0, 2000000u * static_cast<unsigned>(k + 1), {}))
        ::usleep(1000);
    }
    EXPECT_FALSE(rec.finish(err));
    EXPECT_NE(err.find("cannot write"), std::string::npos) << err;
    const RecorderStats s = rec.stats();
    EXPECT_TRUE(rec.failed());
    EXPECT_GE(s.written, 4u);
    EXPECT_LE(s.written, 5u);
    EXPECT_GE(s.lost, 1u);
    expect_valid_dump(d, s.written);
    std::size_t files = 0;
    for (const auto& e : fs::directory_iterator(d)) files += e.path().filename() != "INDEX.txt" ? 1 : 0;
    EXPECT_EQ(files, s.written);  // no partial file
  }
  ::umount(mnt.c_str());
  fs::remove_all(mnt);
}

}  // namespace
}  // namespace kp
