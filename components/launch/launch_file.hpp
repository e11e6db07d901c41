// The launch file: parsed whole before anything starts; every error names FILE:LINE and the key.
//
//   [blackboard]                 # all keys optional
//   name = "followball"          # fb-launch --name wins
//   capacity = 1024
//   pools = ["4K:64", "1M:16"]
//   clock = "wall"               # or "external" (a simulator drives it)
//   [[component]]
//   name = "Head"                # registered name
//   binary = "fb-head"           # next to fb-launch; a path with a '/' is the launch file's
//   args = []                    #   folder's when relative
//   remap = { Turn = "Turn2" }   # --remap FROM=TO each (fb/component.hpp); a top-level remap
//                                #   table applies to every component of the file
//   freq = 10                    # Hz, else the contract's default
//   params = { kp = 2.0 }
//   restart = "never"            # never | on-crash | always; restarts back off 0.1 s doubling
//   max_restarts = 5             #   to 5 s, and give up after max_restarts within
//   restart_window = 60          #   restart_window seconds (a root giving up stops the system)
//   cpus = [1]                   # optional, any table: the CPUs it may run on, and a
//   priority = 50                #   SCHED_FIFO priority 1-99, where the user has the right
//   required = true              # optional, any table: its end ends the launch (in order)
//   optional = true              #   or its failure at start does not (by default it does)
//   log_level = "debug"          # optional, any table or top level: $FB_LOG_LEVEL of its
//                                #   processes (the entry's, the file's, else fb-launch's own)
//   [[process]]                  # not a component: started after the components and roots
//   name = "sim"
//   binary = "fb-sim"
//   args = ["--scenario", "${launch_dir}/demo_scenario.toml", "--csv", "${run_dir}/sim.csv"]
//   activate = ["FollowBall"]    # top level: roots, activated as operator "fb-launch"
//
// In binary and args: ${launch_dir} is the launch file's folder (an input beside the file),
// ${share} the installed share folder (<prefix>/share/followball, or the build tree's), ${run_dir}
// where a run's outputs go (fb-launch --run-dir; created when used); $${ is a literal ${ (for a
// shell snippet's own variables), any other ${ an error. Relative arguments are the
// processes' own business: they run in fb-launch's working directory.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <sys/types.h>
#include <utility>
#include <vector>

#include "fb/activation.hpp"
#include "fb/types.hpp"

namespace fb::launch {

struct Spec {
  std::string name, binary;
  std::vector<std::string> args;
  // Renames it runs with (--remap FROM=TO each): the file's top-level remap, then its own.
  std::vector<std::pair<std::string, std::string>> remap;
  double freq = 0;
  std::vector<std::pair<std::string, fb::Value>> params;
  std::vector<int> param_lines; // of each params key, for errors found against the contract
  std::string ctx;              // "component[0].": how errors name its keys
  std::string restart = "never";
  int max_restarts = 5;
  double restart_window_s = 60;
  bool component = true;
  // required: its end ends the launch (exit 0 if it exited 0, else 1), after its restarts;
  // optional: a failure at start (a non-zero exit within 2 s) does not end it, as it otherwise
  // does.
  bool required = false, optional = false;
  std::string log_level; // debug .. fatal (fb/log.hpp); empty: the file's
  // Real-time placement, where the user has the right (never required): the CPUs it may run on
  // (empty: any) and a SCHED_FIFO priority (0: the normal scheduler).
  std::vector<int> cpus;
  int priority = 0;
  int line = 0; // of its [[component]] / [[process]] table, for errors found after parsing
  pid_t pid = -1;
  int restarts = 0;
  // Restart state: when the next start is due (0: none), its back-off, recent restart times.
  std::int64_t restart_at = 0, started_at = 0;
  double backoff_s = 0.1;
  std::vector<std::int64_t> recent;
  std::vector<fb::Holder> restore;
  bool gave_up = false;
};

struct Config {
  std::string dir; // the launch file's folder, absolute: ${launch_dir}
  bool uses_run_dir = false;
  std::string name;
  std::optional<std::int64_t> capacity;
  std::vector<std::string> pools;
  std::string clock = "wall";
  std::vector<Spec> procs;
  std::vector<std::string> roots;
  std::string log_level; // the file's default for its entries; empty: fb-launch's own
};

// What ${share} and ${run_dir} stand for; an empty one is default_places(the running binary's
// folder, the launch file's stem)'s.
struct Places {
  std::string share, run_dir;
};
// share: BIN_DIR/../share/followball (the install's layout, mirrored in the build tree by
// CMake; FB_SHARE_FROM_BIN); run_dir: $FB_RUN_DIR, else $XDG_STATE_HOME
// (~/.local/state)/followball/runs/RUN.
Places default_places(const std::string &bin_dir, const std::string &run);

// The file parsed whole, or one line naming FILE:LINE and the key and what was expected
// (Errc::invalid_argument). Never throws (a fuzzer holds it to that).
Result<Config> parse_launch(std::string_view text, const std::string &file, Places places = {});
// A file that cannot be read (a directory, say) is such an error too.
Result<Config> load_launch(const std::string &file, Places places = {});
// ARG itself when it names a file; else, for a bare name, SHARE/launch/ARG[.toml]; else one line
// saying where it looked, with the nearest name there.
Result<std::string> find_launch(const std::string &arg, const std::string &share);
// The launch files SHARE/launch holds, by name (fb-launch --list).
std::vector<std::string> shared_launch_files(const std::string &share);

// launch_writer.cpp: the text parse_launch reads back as c (the blackboard's name, capacity,
// pools and clock, the roots, and each entry's name, binary, args, remap, freq, params, restart,
// max_restarts, restart_window, cpus, priority, required, optional and log_level; the file's
// log_level), every string quoted by
// TOML's rules.
std::string write_launch(const Config &c);
// The FollowBall tree's five components, in the seed paper's order (BallPerception, Head, Turn,
// GoStraight, FollowBall), each its fb-<name> binary.
std::vector<Spec> followball_components();
// Those five as a launch file's Config: on an external (lockstep) clock or the wall clock,
// FollowBall activated or only registered.
Config followball_tree(bool external_clock, bool activate);

} // namespace fb::launch
