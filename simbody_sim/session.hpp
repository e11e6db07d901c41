// One fb-sim session: the simulated Nao (World or NaoWorld, render) on a blackboard. Each step
// (10 ms planar; 12 ms, LoLA's cycle, articulated) it publishes the world (joints, odometry,
// Motion/Synchro, ground truth under sim/, a camera frame at Camera/fps; the articulated Nao's
// joint-level sensors too), lets every component due step (lockstep), takes the motion commands
// (a stale one counts as a stop), and moves the world on. At the end it writes the trajectory (CSV,
// PNG).
#pragma once

#include <atomic>
#include <string>
#include <vector>

namespace fb::sim {

struct SessionOptions {
  std::string bb_name, scenario, csv, png;
  std::string joints_csv; // the articulated Nao's joints, IMU and FSRs every cycle ("": none)
  std::string model;      // "planar" or "nao": overrides the scenario's
  // "VAR=VALUE" each: stop once every one of those string variables holds its value ...
  std::vector<std::string> until;
  double hold = 0;       // ... and they have held them this many seconds without a break
  bool realtime = false; // pace to the wall clock
  bool lockstep = false; // drive the blackboard clock (fbd --clock external); implied by it
  bool no_camera = false;
  double duration = 0; // > 0: overrides the scenario's
  double command_timeout = 0.5;
  std::string lola; // --model nao: serve LoLA's socket here (the first robot's joints)
  // More robots, "NS=SCENARIO" each: under NS/ on the same clock, each in a world of its own.
  std::vector<std::string> robots;
};

// The session until its duration, --until, or stop. Exit status: 0, 1 bad input (one line on
// stderr), 4 the blackboard is gone.
int run_session(const SessionOptions &o, const std::atomic<bool> &stop);

} // namespace fb::sim
