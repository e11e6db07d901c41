// fb-launch: starts a whole system from one TOML file (its format: launch_file.hpp) — fbd, the
// component processes, plain processes (a simulator) — activates the roots, restarts what its
// policy says, and stops everything cleanly on SIGINT/SIGTERM (roots deactivated first, so
// actuators are left stopped).
//
//   fb-launch FILE|NAME [--name NAME] [--run-dir DIR] [--duration S] [--attach]
//   fb-launch --list
//
// NAME: a launch file of the share folder (<prefix>/share/followball/launch/NAME.toml).
// A malformed file gets an error naming the line and the key, and nothing is started.
//
// fb-launch owns what it started, and only that: on a name a live fbd already serves it refuses
// (exit 3) unless --attach, and then it starts its processes there but never deactivates what it
// did not activate. Every child dies with it (PR_SET_PDEATHSIG: kill -9 of fb-launch leaves no
// process behind). Exit: 0 clean, 1 bad file or start-up failure, 3 refused (live fbd without
// --attach, a root could not be activated or gave up restarting), 4 fbd gone.
#include <CLI/CLI.hpp>

#include <csignal>
#include <cstdio>
#include <unistd.h>

#include "fb/logging.hpp"
#include "fb/os.hpp"
#include "fb/usage.hpp"
#include "launch_file.hpp"
#include "launcher.hpp"

// NOLINTNEXTLINE(bugprone-exception-escape): only a bug throws here; terminate reports it.
int main(int argc, char **argv) {
  CLI::App app{"fb-launch: start fbd and a system of components from a TOML file"};
  fb::launch::LaunchOptions o;
  bool list = false;
  app.add_option("FILE", o.file, "launch file (TOML), or the name of one in the share folder");
  app.add_option("-n,--name", o.name, "blackboard name (overrides the file's)");
  app.add_option("--run-dir", o.run_dir, "where ${run_dir} points (outputs)");
  app.add_option("--duration", o.duration,
                 "stop by itself after S seconds (0: run until signalled)");
  app.add_flag("--attach", o.attach,
               "run on a blackboard a live fbd already serves; never deactivate what it did not "
               "activate");
  app.add_flag("--list", list, "print the share folder's launch files, one name a line");
  fb::log::add_level_option(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::usage_error(app, e, "fb-launch");
  }
  o.bin_dir = fb::self_dir();
  if (list) {
    for (auto &n : fb::launch::shared_launch_files(fb::launch::default_places(o.bin_dir, "").share))
      std::printf("%s\n", n.c_str());
    return 0;
  }
  if (o.file.empty()) {
    std::fprintf(stderr, "fb-launch: FILE is required (see fb-launch --help)\n");
    return 1;
  }
  sigset_t mask;
  sigemptyset(&mask);
  for (int sg : {SIGINT, SIGTERM, SIGCHLD})
    sigaddset(&mask, sg);
  sigprocmask(SIG_BLOCK, &mask, nullptr);
  std::signal(SIGPIPE, SIG_IGN); // `fb-launch ... | head -1`: the shutdown still runs, in order
  return fb::launch::run_launch(o);
}
