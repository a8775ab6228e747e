// Logger set-up: a stderr sink, the terminal or journald pattern, synchronous or asynchronous with drops.
#include "kp/log.hpp"

#include <pthread.h>
#include <sched.h>
#include <spdlog/async.h>
#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <unistd.h>

#include <array>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <memory>
#include <string>

namespace kp {

namespace {

constexpr std::array<std::string_view, 6> kNames = {"trace", "debug", "info", "warn", "error", "off"};

spdlog::level::level_enum to_spdlog(LogLevel l) {
  switch (l) {
    case LogLevel::kTrace:
      return spdlog::level::trace;
    case LogLevel::kDebug:
      return spdlog::level::debug;
    case LogLevel::kInfo:
      return spdlog::level::info;
    case LogLevel::kWarn:
      return spdlog::level::warn;
    case LogLevel::kError:
      return spdlog::level::err;
    case LogLevel::kOff:
      return spdlog::level::off;
  }
  return spdlog::level::info;
}

// "<N>": the syslog priority of the message's level, which journald reads off the start of a line.
class SyslogPriority : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& m, const std::tm&, spdlog::memory_buf_t& dest) override {
    static constexpr std::array<char, 7> kPriority = {'7', '7', '6', '4', '3', '2', '6'};
    const auto i = static_cast<std::size_t>(m.level);
    dest.push_back('<');
    dest.push_back(i < kPriority.size() ? kPriority[i] : '6');
    dest.push_back('>');
  }
  std::unique_ptr<custom_flag_formatter> clone() const override { return std::make_unique<SyslogPriority>(); }
};

bool g_async = false;
LogOptions g_options;
std::string g_program;

}  // namespace

std::span<const std::string_view> log_level_names() {
  return kNames;
}

std::string_view log_level_name(LogLevel l) {
  const auto i = static_cast<std::size_t>(l);
  return i < kNames.size() ? kNames[i] : "info";
}

std::optional<LogLevel> parse_log_level(std::string_view name) {
  for (std::size_t i = 0; i < kNames.size(); ++i)
    if (name == kNames[i]) return static_cast<LogLevel>(i);
  return std::nullopt;
}

LogStyle stderr_log_style() {
  if (std::getenv("JOURNAL_STREAM") != nullptr) return LogStyle::kJournal;
  return ::isatty(STDERR_FILENO) == 1 ? LogStyle::kTerminal : LogStyle::kPlain;
}

void init_logging(const LogOptions& options) {
  g_program = std::string(options.program);
  g_options = options;
  g_options.program = g_program;
  const LogOptions& o = g_options;
  const LogStyle style = o.style.value_or(stderr_log_style());
  auto sink = std::make_shared<spdlog::sinks::stderr_color_sink_mt>(
      style == LogStyle::kTerminal ? spdlog::color_mode::always : spdlog::color_mode::never);
  auto formatter = std::make_unique<spdlog::pattern_formatter>();
  if (style == LogStyle::kJournal)
    formatter->add_flag<SyslogPriority>('*').set_pattern("%*%l: %v");
  else
    formatter->set_pattern(std::string(o.program) + ": %^%l%$: %v");
  sink->set_formatter(std::move(formatter));
  std::shared_ptr<spdlog::logger> logger;
  const std::string name(o.program);
  spdlog::drop(name);
  if (o.mode == LogMode::kAsync) {
    spdlog::init_thread_pool(o.queue, 1, [] { become_background_thread(); });
    logger = std::make_shared<spdlog::async_logger>(name, std::move(sink), spdlog::thread_pool(),
                                                    spdlog::async_overflow_policy::overrun_oldest);
  } else {
    logger = std::make_shared<spdlog::logger>(name, std::move(sink));
  }
  g_async = o.mode == LogMode::kAsync;  // (init_logging(kSync) from flush_logging clears it)
  logger->set_level(to_spdlog(o.level));
  logger->flush_on(spdlog::level::trace);
  spdlog::set_default_logger(std::move(logger));
}

void set_log_level(LogLevel l) {
  spdlog::default_logger_raw()->set_level(to_spdlog(l));
}

std::uint64_t log_messages_dropped() {
  if (!g_async) return 0;
  const auto pool = spdlog::thread_pool();
  return pool ? pool->overrun_counter() : 0;
}

int run_guarded(std::string_view program, int (*body)(int, char**), int argc, char** argv) noexcept {
  const int n = static_cast<int>(program.size());
  try {
    return body(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%.*s: unexpected error: %s\n", n, program.data(), e.what());
  } catch (...) {
    std::fprintf(stderr, "%.*s: unexpected error\n", n, program.data());
  }
  return 3;
}

void flush_logging() {
  if (!g_async) {
    spdlog::default_logger_raw()->flush();
    return;
  }
  const std::uint64_t dropped = log_messages_dropped();
  const std::shared_ptr<spdlog::logger> queued = spdlog::default_logger();
  LogOptions sync = g_options;
  sync.mode = LogMode::kSync;
  init_logging(sync);  // the default logger from here on
  // the registry holds the last reference to the pool: its destructor lets the logger thread write out what
  // is queued and joins it, before the queued logger is destroyed here (after the join, no thread uses it)
  spdlog::details::registry::instance().set_tp(nullptr);
  if (dropped) spdlog::warn("the log queue was full: {} messages dropped", dropped);
}

void become_background_thread() {
  sigset_t all;
  sigfillset(&all);
  pthread_sigmask(SIG_BLOCK, &all, nullptr);
  const sched_param normal{};
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal);  // (lowering is always allowed)
}

}  // namespace kp
