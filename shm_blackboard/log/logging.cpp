// fb/logging.hpp: one mutex guards the sinks and the rate limit; a line below the level never
// takes it.
#include "fb/logging.hpp"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <mutex>

#include "fb/os.hpp"

namespace fb::log {

namespace {

LogLevel initial_level() {
  const char *e = std::getenv("FB_LOG_LEVEL");
  if (!e || !*e)
    return LogLevel::info;
  if (auto l = parse_level(e))
    return *l;
  std::fprintf(stderr, "FB_LOG_LEVEL=%s: %s; logging at info\n", e, level_error(e).c_str());
  return LogLevel::info;
}

std::atomic<int> g_level{int(initial_level())};

struct State {
  std::mutex mu;
  std::string name = program_invocation_short_name;
  Blackboard *bb = nullptr;
  double tokens = kBurst;
  std::int64_t refilled_ns = 0;
  std::uint64_t held_back = 0;
};
State &state() {
  static State s;
  return s;
}

// The rate limit: a bucket of kBurst lines refilled at kPerSecond.
bool take_token(State &s) {
  std::int64_t now = mono_ns();
  if (s.refilled_ns)
    s.tokens = std::min<double>(kBurst, s.tokens + double(now - s.refilled_ns) * 1e-9 * kPerSecond);
  s.refilled_ns = now;
  if (s.tokens < 1)
    return false;
  s.tokens -= 1;
  return true;
}

void emit(State &s, LogLevel l, std::string_view text) {
  LogLine line;
  line.wall_ns = wall_clock_ns();
  line.level = l;
  line.name = s.name;
  line.text = std::string(text);
  std::string out = format_line(line);
  std::fwrite(out.data(), 1, out.size(), stderr);
  if (s.bb)
    s.bb->log(l, text, s.name);
}

} // namespace

std::string level_error(const std::string &s) {
  return parse_level(s) ? std::string()
                        : "expected debug, info, warn, error or fatal, got '" + s + "'";
}

void set_name(std::string_view n) {
  std::lock_guard g(state().mu);
  state().name = std::string(n);
}
const std::string &name() {
  return state().name;
}
void set_level(LogLevel l) {
  g_level.store(int(l), std::memory_order_relaxed);
}
LogLevel level() {
  return LogLevel(g_level.load(std::memory_order_relaxed));
}
void attach(Blackboard &bb) {
  std::lock_guard g(state().mu);
  state().bb = &bb;
}
void detach() {
  std::lock_guard g(state().mu);
  state().bb = nullptr;
}

bool write(LogLevel l, std::string_view text) {
  if (!enabled(l))
    return false;
  State &s = state();
  std::lock_guard g(s.mu);
  if (!take_token(s)) {
    ++s.held_back;
    return false;
  }
  if (s.held_back) {
    emit(s, LogLevel::warn,
         fmt::format("{} lines not logged (the rate limit: {} at once, then {}/s)", s.held_back,
                     kBurst, kPerSecond));
    s.held_back = 0;
  }
  emit(s, l, text);
  return true;
}

} // namespace fb::log
