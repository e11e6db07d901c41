// Logging for components and tools: levels, the process's name, a timestamp, a rate limit, and
// two sinks: stderr (one line: `18:30:01.123 WARN  Head: text`) and, once attached, the
// blackboard's log ring (fb/log.hpp), where fbctl log, fb-web's console and fb-record's
// foxglove.Log channel read it. Formatting is fmt's:
//   fb::log::info("ball at {:.2f} m", d);
//   fb::log::warn("Camera/image: {}", st.message());
// The level is the process's: --log-level on every tool (add_level_option), else $FB_LOG_LEVEL
// (fb-launch sets it from a launch file's log_level), else info. Lines below it cost a compare.
// Thread-safe. The rate limit (kBurst lines, then kPerSecond) keeps a line logged every step
// from flooding the ring: what it holds back is counted in one warning when it lets lines through.
#pragma once

#include <fmt/core.h>
#include <string>
#include <string_view>

#include "fb/log.hpp"

namespace fb::log {

inline constexpr int kBurst = 200;
inline constexpr int kPerSecond = 50;

// Who writes (the component's or tool's name; default: the program's name).
void set_name(std::string_view name);
const std::string &name();
void set_level(LogLevel l);
LogLevel level();
inline bool enabled(LogLevel l) {
  return l >= level();
}
// Lines go to bb's ring too from now on, until detach(), which must come before bb goes.
void attach(Blackboard &bb);
void detach();
// Writes one line at level l (if enabled and within the rate limit). Returns whether it did.
bool write(LogLevel l, std::string_view text);

template <class... A> void debug(fmt::format_string<A...> f, A &&...a) {
  if (enabled(LogLevel::debug))
    write(LogLevel::debug, fmt::format(f, std::forward<A>(a)...));
}
template <class... A> void info(fmt::format_string<A...> f, A &&...a) {
  if (enabled(LogLevel::info))
    write(LogLevel::info, fmt::format(f, std::forward<A>(a)...));
}
template <class... A> void warn(fmt::format_string<A...> f, A &&...a) {
  if (enabled(LogLevel::warn))
    write(LogLevel::warn, fmt::format(f, std::forward<A>(a)...));
}
template <class... A> void error(fmt::format_string<A...> f, A &&...a) {
  if (enabled(LogLevel::error))
    write(LogLevel::error, fmt::format(f, std::forward<A>(a)...));
}
template <class... A> void fatal(fmt::format_string<A...> f, A &&...a) {
  write(LogLevel::fatal, fmt::format(f, std::forward<A>(a)...));
}

// The one line a bad level gets ("" when s is a level).
std::string level_error(const std::string &s);

// CLI11 (templated, so this library does not depend on it): --log-level LEVEL.
template <class App> void add_level_option(App &app) {
  app.template add_option_function<std::string>(
         "--log-level", [](const std::string &s) { set_level(*parse_level(s)); },
         "debug, info, warn, error or fatal (default $FB_LOG_LEVEL, else info)")
      ->check(level_error, "LEVEL");
}

} // namespace fb::log
