// Unit tests of the progress line: its text, drawn on a terminal (a pseudo-terminal here), silent on a pipe.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

#include "kp/progress.hpp"

namespace kp {
namespace {

TEST(Progress, TheLineSaysCountShareRateAndTimeLeft) {
  EXPECT_EQ(Progress::line("replay", "frames", 12, 40, 3.0),
            "replay 12/40 frames (30 %), 4.0 frames/s, 7 s left");
  EXPECT_EQ(Progress::line("bench", "constellations", 1, 200, 2.0),
            "bench 1/200 constellations (0 %), 0.5 constellations/s, 6:38 left");
  EXPECT_EQ(Progress::line("replay", "frames", 40, 40, 10.0), "replay 40/40 frames (100 %), 4.0 frames/s");
  EXPECT_EQ(Progress::line("replay", "frames", 5, 0, 0.0), "replay 5 frames, 0.0 frames/s");  // total unknown
}

// What the master side of a pseudo-terminal reads, without waiting.
std::string drain(int master) {
  std::string s;
  char buf[512];
  for (ssize_t n; (n = ::read(master, buf, sizeof buf)) > 0;) s.append(buf, static_cast<std::size_t>(n));
  return s;
}

TEST(Progress, DrawnOnATerminalAndEndedWithANewline) {
  const int master = ::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
  ASSERT_GE(master, 0);
  ASSERT_EQ(::grantpt(master), 0);
  ASSERT_EQ(::unlockpt(master), 0);
  const int slave = ::open(::ptsname(master), O_RDWR | O_NOCTTY);
  ASSERT_GE(slave, 0);
  {
    Progress p("replay", "frames", 3, slave);
    EXPECT_TRUE(p.shown());
    p.step();
    p.step();
    p.step();  // the last one is drawn whatever the time
  }
  const std::string out = drain(master);
  EXPECT_NE(out.find("replay 3/3 frames (100 %)"), std::string::npos) << out;
  EXPECT_NE(out.find('\r'), std::string::npos);
  EXPECT_NE(out.find('\n'), std::string::npos);  // (the terminal may turn it into \r\n)
  ::close(slave);
  ::close(master);
}

TEST(Progress, SilentOnAPipeAndWhenQuiet) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  ASSERT_EQ(::fcntl(fds[0], F_SETFL, O_NONBLOCK), 0);
  {
    Progress p("replay", "frames", 2, fds[1]);
    EXPECT_FALSE(p.shown());
    p.step(2);
  }
  char c = 0;
  EXPECT_EQ(::read(fds[0], &c, 1), -1) << "nothing written to a pipe";
  ::close(fds[0]);
  ::close(fds[1]);
  const int master = ::posix_openpt(O_RDWR | O_NOCTTY);
  ASSERT_GE(master, 0);
  ASSERT_EQ(::grantpt(master), 0);
  ASSERT_EQ(::unlockpt(master), 0);
  const int slave = ::open(::ptsname(master), O_RDWR | O_NOCTTY);
  Progress quiet("replay", "frames", 2, slave, true);
  EXPECT_FALSE(quiet.shown());
  ::close(slave);
  ::close(master);
}

}  // namespace
}  // namespace kp
