// Line outputs: a full file keeps only complete lines and refuses the rest; the writer thread's ring drops
// and counts what does not fit, and never reorders.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "kp/line_output.hpp"

namespace kp {
namespace {

namespace fs = std::filesystem;

// A file size limit (RLIMIT_FSIZE) stands in for a full disk: writes past it fail (EFBIG) as they would with
// ENOSPC, and SIGXFSZ is ignored for the test's duration.
class FullDisk {
 public:
  explicit FullDisk(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &old_);
    old_handler_ = std::signal(SIGXFSZ, SIG_IGN);
    rlimit lim{bytes, old_.rlim_max};
    setrlimit(RLIMIT_FSIZE, &lim);
  }
  ~FullDisk() {
    setrlimit(RLIMIT_FSIZE, &old_);
    std::signal(SIGXFSZ, old_handler_);
  }
  FullDisk(const FullDisk&) = delete;
  FullDisk& operator=(const FullDisk&) = delete;

 private:
  rlimit old_{};
  void (*old_handler_)(int) = nullptr;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

fs::path temp_file(const std::string& name) {
  return fs::temp_directory_path() / ("kp_lines_" + std::to_string(::getpid()) + "_" + name);
}

// "line 000042 ...\n", 32 bytes
std::string numbered(int k) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "line %06d abcdefghijklmnopqrs\n", k);
  return buf;
}

TEST(LineFile, AFullDiskLeavesOnlyCompleteLinesAndRefusesTheRest) {
  const fs::path p = temp_file("full");
  LineFile f;
  std::string err;
  ASSERT_TRUE(f.open(p.string(), err)) << err;
  int written = 0;
  {
    FullDisk full(1000);  // 31 lines of 32 bytes and part of the 32nd
    for (int k = 0; k < 100 && f.line(numbered(k)); ++k) ++written;
    // a run of lines in one write, cut in its middle, keeps its complete lines too
  }
  EXPECT_EQ(written, 31);
  EXPECT_TRUE(f.failed());
  EXPECT_NE(f.error().find("ends with a complete line"), std::string::npos) << f.error();
  EXPECT_FALSE(f.line(numbered(99)));  // refused after the failure, even with room again
  EXPECT_FALSE(f.close(err));
  const std::string text = slurp(p);
  EXPECT_EQ(text.size(), 31u * 32u);
  EXPECT_EQ(text.back(), '\n');
  EXPECT_EQ(text.substr(30 * 32), numbered(30));
  fs::remove(p);
}

TEST(LineFile, ATwoPartWriteCutInTheMiddleKeepsItsCompleteLines) {
  const fs::path p = temp_file("two");
  LineFile f;
  std::string err;
  ASSERT_TRUE(f.open(p.string(), err)) << err;
  std::string a, b;
  for (int k = 0; k < 10; ++k) a += numbered(k);
  for (int k = 10; k < 20; ++k) b += numbered(k);
  {
    FullDisk full(15 * 32 + 7);
    EXPECT_FALSE(f.write(a, b));
  }
  f.close(err);
  EXPECT_EQ(slurp(p), a + b.substr(0, 5 * 32));
  fs::remove(p);
}

TEST(AsyncLines, EveryLineIsWrittenInOrderOrDroppedAndCounted) {
  const fs::path p = temp_file("async");
  LineFile f;
  std::string err;
  ASSERT_TRUE(f.open(p.string(), err)) << err;
  AsyncLines q(f, 4096);  // 128 lines: the producer outruns the writer now and then
  q.start();
  for (int k = 0; k < 20000; ++k) EXPECT_TRUE(q.line(numbered(k)));
  q.finish();
  ASSERT_TRUE(f.close(err)) << err;
  EXPECT_EQ(q.written_lines() + q.dropped(), 20000u);
  const std::string text = slurp(p);
  EXPECT_EQ(text.size(), q.written_lines() * 32u);
  std::istringstream in(text);
  int last = -1;
  for (std::string line; std::getline(in, line);) {
    const int k = std::stoi(line.substr(5, 6));
    EXPECT_GT(k, last);
    EXPECT_EQ(line + "\n", numbered(k));
    last = k;
  }
  fs::remove(p);
}

TEST(AsyncLines, AFailedFileIsReportedToTheProducer) {
  const fs::path p = temp_file("asyncfull");
  LineFile f;
  std::string err;
  ASSERT_TRUE(f.open(p.string(), err)) << err;
  bool refused = false;
  {
    FullDisk full(640);
    AsyncLines q(f, 1 << 16);
    q.start();
    for (int k = 0; k < 200000 && !refused; ++k) refused = !q.line(numbered(k));
    q.finish();
  }
  EXPECT_TRUE(refused);
  EXPECT_FALSE(f.close(err));
  EXPECT_NE(err.find("cannot write"), std::string::npos);
  EXPECT_EQ(slurp(p).size() % 32u, 0u);
  fs::remove(p);
}

}  // namespace
}  // namespace kp
