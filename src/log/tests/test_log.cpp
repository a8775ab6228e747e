// The logger: level names, the journald and terminal line styles, and the asynchronous queue's drop count.
#include <gtest/gtest.h>

#include <sstream>
#include <string>

#include "kp/log.hpp"

namespace kp {
namespace {

std::size_t lines(const std::string& s) {
  std::size_t n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

LogOptions options(LogLevel level, LogMode mode, std::size_t queue, LogStyle style) {
  LogOptions o;
  o.program = "kp-test";
  o.level = level;
  o.mode = mode;
  o.queue = queue;
  o.style = style;
  return o;
}

TEST(Log, LevelNamesRoundTripAndUnknownNamesAreRefused) {
  for (LogLevel l : {LogLevel::kTrace, LogLevel::kDebug, LogLevel::kInfo, LogLevel::kWarn, LogLevel::kError,
                     LogLevel::kOff})
    EXPECT_EQ(parse_log_level(log_level_name(l)), l);
  EXPECT_FALSE(parse_log_level("verbose"));
  EXPECT_FALSE(parse_log_level("INFO"));
}

TEST(Log, WithoutATerminalLinesCarryTheSyslogPriorityForJournald) {
  init_logging(options(LogLevel::kInfo, LogMode::kSync, 1024, LogStyle::kJournal));
  testing::internal::CaptureStderr();
  spdlog::warn("bus-off on {}", "can0");
  spdlog::info("ready");
  spdlog::debug("not shown at info");
  const std::string out = testing::internal::GetCapturedStderr();
  EXPECT_EQ(out, "<4>warning: bus-off on can0\n<6>info: ready\n");
}

TEST(Log, InAPipeLinesNameTheProgramAndTheLevelWithoutColour) {
  init_logging(options(LogLevel::kInfo, LogMode::kSync, 1024, LogStyle::kPlain));
  testing::internal::CaptureStderr();
  spdlog::error("cannot write {}", "out.jsonl");
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "kp-test: error: cannot write out.jsonl\n");
}

TEST(Log, OnATerminalLinesNameTheProgramAndTheLevel) {
  init_logging(options(LogLevel::kDebug, LogMode::kSync, 1024, LogStyle::kTerminal));
  testing::internal::CaptureStderr();
  spdlog::debug("shown at debug");
  set_log_level(LogLevel::kError);
  spdlog::warn("not shown at error");
  const std::string out = testing::internal::GetCapturedStderr();
  EXPECT_NE(out.find("kp-test: "), std::string::npos) << out;
  EXPECT_NE(out.find("debug"), std::string::npos) << out;
  EXPECT_NE(out.find(": shown at debug\n"), std::string::npos) << out;
  EXPECT_EQ(out.find("not shown"), std::string::npos) << out;
}

// A flood into a queue of 8: every message is either written or counted as dropped, never waited for.
TEST(Log, TheAsynchronousQueueCountsWhatItDrops) {
  init_logging(options(LogLevel::kInfo, LogMode::kAsync, 8, LogStyle::kPlain));
  testing::internal::CaptureStderr();
  constexpr int kSent = 5000;
  for (int i = 0; i < kSent; ++i) spdlog::info("message {}", i);
  const std::uint64_t dropped = log_messages_dropped();
  flush_logging();  // drains the queue; says how many were dropped
  const std::string out = testing::internal::GetCapturedStderr();
  const std::size_t written = lines(out) - (dropped ? 1 : 0);
  EXPECT_EQ(written + dropped, static_cast<std::size_t>(kSent)) << out.substr(0, 200);
  if (dropped) {
    EXPECT_NE(out.find("messages dropped"), std::string::npos);
  }
  spdlog::info("logging still works after the queue is flushed");
}

}  // namespace
}  // namespace kp
