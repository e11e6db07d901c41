// fbctl log: the blackboard's log ring (fb/log.hpp), oldest line first; --follow carries on
// (across fbd restarts, as watch does).
#include <cstdio>
#include <fnmatch.h>

#include "fb/log.hpp"
#include "fbctl_common.hpp"
#include "local.hpp"

namespace fb::cli {

namespace {

void print_line(const LogLine &l) {
  if (ctx().json) {
    out_json({{"seq", l.seq},
              {"wall_ns", l.wall_ns},
              {"bb_ns", l.bb_ns},
              {"level", std::string(level_name(l.level))},
              {"name", l.name},
              {"pid", l.pid},
              {"text", l.text}});
    return;
  }
  std::string s = format_line(l);
  std::fwrite(s.data(), 1, s.size(), stdout);
}

// One blackboard's lines until count are printed (0: all there are, or with follow: forever).
void show(const std::string &pattern, LogLevel min, bool follow, int count, int &printed) {
  LogReader r(bb());
  std::uint64_t lost = 0;
  for (;;) {
    for (auto &l : r.poll())
      if (l.level >= min && (pattern.empty() || fnmatch(pattern.c_str(), l.name.c_str(), 0) == 0)) {
        print_line(l);
        if (count && ++printed >= count)
          return;
      }
    std::fflush(stdout);
    if (r.lost() != lost) {
      std::fprintf(stderr, "fbctl: %llu log lines were overwritten before they could be read\n",
                   (unsigned long long)(r.lost() - lost));
      lost = r.lost();
    }
    if (!follow)
      return;
    if (auto st = r.wait(after(std::chrono::seconds(1))); !st && st.code() != Errc::timeout)
      fail(st.error());
  }
}

} // namespace

void cmd_log(const std::string &name, const std::string &level, bool follow, int count) {
  auto min = parse_level(level.empty() ? "debug" : level);
  if (!min)
    fail(1, "bad --level '" + level + "': expected debug, info, warn, error or fatal");
  int printed = 0;
  if (!follow)
    return show(name, *min, false, count, printed);
  surviving_fbd([&] { show(name, *min, true, count, printed); });
}

} // namespace fb::cli
