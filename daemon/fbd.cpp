// fbd: owns one shared-memory blackboard (the logic is fb::run_daemon, fb/daemon.hpp).
#include <CLI/CLI.hpp>

#include <csignal>

#include "fb/blackboard.hpp"
#include "fb/daemon.hpp"
#include "fb/logging.hpp"
#include "fb/usage.hpp"

// NOLINTNEXTLINE(bugprone-exception-escape): only a bug throws here; terminate reports it.
int main(int argc, char **argv) {
  // Blocked before anything else, so a signal that arrives while fbd sets up still removes the
  // segment (run_daemon takes them from a signalfd).
  sigset_t mask = fb::daemon_signals();
  sigprocmask(SIG_BLOCK, &mask, nullptr);
  // A log reader gone (`fbd | head -1`, a closed terminal) must not kill fbd: a death by SIGPIPE
  // would leave the segment behind. Its writes to stderr just fail.
  std::signal(SIGPIPE, SIG_IGN);
  CLI::App app{"fbd: the followball shared-memory blackboard daemon"};
  fb::DaemonOptions o;
  o.name = fb::Blackboard::default_name();
  std::string clock = "wall";
  app.add_option("-n,--name", o.name, "blackboard name (default $FB_BLACKBOARD or 'default')");
  app.add_option("--capacity", o.capacity, "user variables the blackboard holds")
      ->check(CLI::Range(1u, 1u << 20));
  app.add_option("--pool", o.pools, "blob pool SIZE:COUNT (SIZE in bytes, or with K/M); repeatable")
      ->take_all();
  app.add_option("--max-attach-per-process", o.max_attach_per_process,
                 "attachments one process may hold at once (0: no limit)")
      ->capture_default_str()
      ->check(CLI::Range(0, fb::kMaxProcesses - fb::kOperatorSlots));
  app.add_option("--mode", o.mode, "segment permissions, octal")->capture_default_str();
  app.add_option("--clock", clock, "blackboard clock: wall or external (driven by a simulator)")
      ->check(CLI::IsMember({"wall", "external"}));
  fb::log::add_level_option(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::usage_error(app, e, "fbd");
  }
  o.external_clock = clock == "external";
  o.log_level = fb::log::level();
  return fb::run_daemon(o);
}
