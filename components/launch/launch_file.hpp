// The launch file (format at the top of fb_launch.cpp): parsed whole before anything starts;
// every error names FILE:LINE and the key.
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
  std::string name;
  std::optional<std::int64_t> capacity;
  std::vector<std::string> pools;
  std::string clock = "wall";
  std::vector<Spec> procs;
  std::vector<std::string> roots;
};

// The file parsed whole, or one line naming FILE:LINE and the key and what was expected
// (Errc::invalid_argument). Never throws (a fuzzer holds it to that).
Result<Config> parse_launch(std::string_view text, const std::string &file);
// A file that cannot be read (a directory, say) is such an error too.
Result<Config> load_launch(const std::string &file);

// launch_writer.cpp: the text parse_launch reads back as c (the blackboard's name, capacity,
// pools and clock, the roots, and each entry's name, binary, args, remap, freq, params, restart,
// max_restarts, restart_window, cpus and priority), every string quoted by TOML's rules.
std::string write_launch(const Config &c);
// The FollowBall tree's five components, in the seed paper's order (BallPerception, Head, Turn,
// GoStraight, FollowBall), each its fb-<name> binary.
std::vector<Spec> followball_components();
// Those five as a launch file's Config: on an external (lockstep) clock or the wall clock,
// FollowBall activated or only registered.
Config followball_tree(bool external_clock, bool activate);

} // namespace fb::launch
