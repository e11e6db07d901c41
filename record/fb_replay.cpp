// fb-replay: a recording (fb-record's MCAP) written back into a blackboard (fb/record.hpp).
//   fb-replay FILE -b NAME [--rate X] [--lockstep] [--include GLOB]... [--exclude GLOB]...
//             [--start S] [--end S] [--loop]
// Exit: 0 done, 1 bad input (options, not an MCAP file, --lockstep on a wall-clock blackboard),
// 2 no such file, 3 some messages were refused (an actuator's holder, another type), 4 no
// blackboard.
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>

#include "fb/blackboard.hpp"
#include "fb/logging.hpp"
#include "fb/record.hpp"
#include "fb/usage.hpp"

using namespace fb;

namespace {
std::atomic<bool> g_stop{false};

void add_options(CLI::App &app, record::ReplayOptions &o) {
  app.add_option("file", o.file, "the MCAP file (fb-record's)")->required();
  app.add_option("-b,--blackboard", o.blackboard, "the blackboard to write into");
  app.add_option("--rate", o.rate,
                 "X times the recorded speed (default 1; with --lockstep: "
                 "as fast as the components step)")
      ->check(CLI::Range(0.001, 1000.0));
  app.add_flag("--lockstep", o.lockstep,
               "drive the blackboard clock (fbd --clock external) from the recorded times");
  app.add_option("--include", o.include, "replay matching variables (default: all)");
  app.add_option("--exclude", o.exclude, "do not replay matching variables");
  app.add_option("--start", o.start_s, "from S seconds after the recording's start")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--end", o.end_s, "to S seconds after the recording's start")
      ->check(CLI::PositiveNumber);
  app.add_flag("--loop", o.loop, "start again at the end, until SIGINT");
}
} // namespace

// NOLINTNEXTLINE(bugprone-exception-escape): only a bug throws here; terminate reports it.
int main(int argc, char **argv) {
  CLI::App app{"fb-replay: write a recording back into a blackboard, on its recorded time"};
  record::ReplayOptions o;
  o.blackboard = Blackboard::default_name();
  add_options(app, o);
  fb::log::add_level_option(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::usage_error(app, e, "fb-replay");
  }
  std::signal(SIGINT, [](int) { g_stop = true; });
  std::signal(SIGTERM, [](int) { g_stop = true; });
  auto r = record::replay(o, g_stop);
  if (!r) {
    std::fprintf(stderr, "fb-replay: %s\n", r.message().c_str());
    Errc c = r.code();
    return c == Errc::not_found ? 2 : c == Errc::no_daemon || c == Errc::version_mismatch ? 4 : 1;
  }
  for (auto &[var, why] : r->refusals)
    std::fprintf(stderr, "fb-replay: %s: refused: %s\n", printable(var).c_str(), why.c_str());
  if (!r->stopped.empty())
    std::fprintf(stderr, "fb-replay: the recording ends early: %s\n", r->stopped.c_str());
  std::fprintf(stderr, "fb-replay: wrote %llu messages (%llu refused) in %.2f s%s\n",
               (unsigned long long)r->written, (unsigned long long)r->refused, r->seconds,
               o.loop ? (", " + std::to_string(r->loops) + " loops").c_str() : "");
  return r->refused ? 3 : 0;
}
