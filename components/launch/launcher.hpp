// fb-launch's logic (components/launch/fb_launch.cpp is its command line): a whole system from
// one launch file (launch_file.hpp) — fbd, the component processes, plain processes — with the
// roots activated, restarts by policy, and a clean stop on SIGINT/SIGTERM.
#pragma once

#include <string>

namespace fb::launch {

struct LaunchOptions {
  std::string file;    // the launch file
  std::string name;    // overrides the file's blackboard name
  double duration = 0; // > 0: stop by itself after this many seconds
  bool attach = false; // run on a blackboard a live fbd already serves
  std::string bin_dir; // where binaries named without a '/' are found
  std::string run_dir; // ${run_dir}; empty: default_places'
};

// FILE is a path or a launch file's name in the share folder (find_launch). Checks everything it
// can before starting anything (the file, each binary, each component's params against its
// contract), then runs until signalled or the duration ends. The caller blocks SIGINT, SIGTERM and
// SIGCHLD first. Exit status: 0 clean, 1 bad file or start-up failure, 3 refused (a live fbd
// without attach, a root not activated or given up), 4 fbd gone.
int run_launch(const LaunchOptions &o);

} // namespace fb::launch
