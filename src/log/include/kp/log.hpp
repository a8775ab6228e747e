// The process's logger (spdlog): levels, plain lines for journald, and a never-blocking mode for the loop.
#pragma once

#include <spdlog/spdlog.h>

#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

namespace kp {

/// Log levels, most verbose first.
enum class LogLevel : std::uint8_t { kTrace, kDebug, kInfo, kWarn, kError, kOff };

/// "trace", "debug", "info", "warn", "error", "off": the names of the levels in the enum's order.
std::span<const std::string_view> log_level_names();
/// The name of a level.
std::string_view log_level_name(LogLevel l);
/// The level of a name (as log_level_name gives it); none for anything else.
std::optional<LogLevel> parse_log_level(std::string_view name);

/// How log calls reach standard error.
enum class LogMode : std::uint8_t {
  kSync,   ///< written by the calling thread (replay, calibrate, config, benchmarks: no threads)
  kAsync,  ///< queued (bounded) and written by one logger thread; when the queue is full the oldest
           ///< message is dropped and counted, so a log call never waits (the run loop)
};

/// How a line looks.
enum class LogStyle : std::uint8_t {
  kTerminal,  ///< "program: level: message", the level coloured
  kPlain,     ///< "program: level: message" (a pipe or a file)
  kJournal,   ///< "<4>warning: message": journald turns the syslog priority prefix into the entry's priority
};

/// The style for standard error: journald's when systemd connected it to the journal ($JOURNAL_STREAM),
/// the terminal's when it is one, plain otherwise.
LogStyle stderr_log_style();

/// What init_logging sets up.
struct LogOptions {
  std::string_view program = "kinect-perception";
  LogLevel level = LogLevel::kInfo;
  LogMode mode = LogMode::kSync;
  std::size_t queue = 1024;       ///< messages the asynchronous queue holds (kAsync)
  std::optional<LogStyle> style;  ///< default: stderr_log_style()
};

/// Replaces the default logger; every component logs through spdlog's default logger after this.
void init_logging(const LogOptions& o);
/// Changes the level (the config's run.log_level, after the command line's was applied).
void set_log_level(LogLevel l);
/// Messages the asynchronous queue dropped since init_logging (0 in kSync mode).
std::uint64_t log_messages_dropped();
/// Runs a program's body; anything it throws past its subcommands (out of memory, a library's exception) ends
/// with "program: unexpected error: ..." on standard error and status 3 instead of std::terminate.
int run_guarded(std::string_view program, int (*body)(int, char**), int argc, char** argv) noexcept;

/// Writes out what is queued and stops the logger thread (kAsync); harmless otherwise.
void flush_logging();

/// Makes the calling thread a background one (a writer, the logger): normal scheduling whatever it inherited
/// (a unit's SCHED_FIFO must not put disk writes above the loop) and every signal blocked (they go to the
/// loop's thread).
void become_background_thread();

}  // namespace kp
