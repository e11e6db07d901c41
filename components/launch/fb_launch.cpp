// fb-launch: starts a whole system from one TOML file — fbd, the component processes, plain
// processes (a simulator) — activates the roots, restarts what its policy says, and stops
// everything cleanly on SIGINT/SIGTERM (roots deactivated first, so actuators are left stopped).
//
//   fb-launch FILE [--name NAME] [--duration S] [--attach]
//
//   [blackboard]                 # all keys optional
//   name = "followball"          # --name wins
//   capacity = 1024
//   pools = ["4K:64", "1M:16"]
//   clock = "wall"               # or "external" (a simulator drives it)
//   [[component]]
//   name = "Head"                # registered name
//   binary = "fb-head"           # next to fb-launch, or a path
//   args = []
//   remap = { Turn = "Turn2" }   # --remap FROM=TO each (fb/component.hpp); a top-level remap
//                                #   table applies to every component of the file
//   freq = 10                    # Hz, else the contract's default
//   params = { kp = 2.0 }
//   restart = "never"            # never | on-crash | always; restarts back off 0.1 s doubling
//   max_restarts = 5             #   to 5 s, and give up after max_restarts within
//   restart_window = 60          #   restart_window seconds (a root giving up stops the system)
//   cpus = [1]                   # optional, any table: the CPUs it may run on, and a
//   priority = 50                #   SCHED_FIFO priority 1-99, where the user has the right
//   [[process]]                  # not a component: started after the components and roots
//   name = "sim"
//   binary = "fb-sim"
//   args = ["--realtime"]
//   activate = ["FollowBall"]    # top level: roots, activated as operator "fb-launch"
//
// A malformed file gets an error naming the line and the key, and nothing is started.
//
// fb-launch owns what it started, and only that: on a name a live fbd already serves it refuses
// (exit 3) unless --attach, and then it starts its processes there but never deactivates what it
// did not activate. Every child dies with it (PR_SET_PDEATHSIG: kill -9 of fb-launch leaves no
// process behind). Exit: 0 clean, 1 bad file or start-up failure, 3 refused (live fbd without
// --attach, a root could not be activated or gave up restarting), 4 fbd gone.
#include <CLI/CLI.hpp>

#include <csignal>
#include <unistd.h>

#include "fb/os.hpp"
#include "fb/usage.hpp"
#include "launcher.hpp"

// NOLINTNEXTLINE(bugprone-exception-escape): only a bug throws here; terminate reports it.
int main(int argc, char **argv) {
  CLI::App app{"fb-launch: start fbd and a system of components from a TOML file"};
  fb::launch::LaunchOptions o;
  app.add_option("FILE", o.file, "launch file (TOML)")->required();
  app.add_option("-n,--name", o.name, "blackboard name (overrides the file's)");
  app.add_option("--duration", o.duration,
                 "stop by itself after S seconds (0: run until signalled)");
  app.add_flag("--attach", o.attach,
               "run on a blackboard a live fbd already serves; never deactivate what it did not "
               "activate");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::usage_error(app, e, "fb-launch");
  }
  o.bin_dir = fb::self_dir();
  sigset_t mask;
  sigemptyset(&mask);
  for (int sg : {SIGINT, SIGTERM, SIGCHLD})
    sigaddset(&mask, sg);
  sigprocmask(SIG_BLOCK, &mask, nullptr);
  std::signal(SIGPIPE, SIG_IGN); // `fb-launch ... | head -1`: the shutdown still runs, in order
  return fb::launch::run_launch(o);
}
