// fb-sim: the simulated Nao on the blackboard. Executes the nao_io motion commands in a Simbody
// world, renders the active camera into Camera/image (zero-copy, at Camera/fps), publishes joint
// positions, odometry, Motion/Synchro and ground truth under sim/, and writes a CSV trajectory
// and a top-down PNG of the run (the session: session.cpp).
//   fb-sim [-b NAME] [--scenario FILE] [--model planar|nao] [--realtime | --lockstep]
//          [--duration S] [--csv F] [--png F] [--no-camera] [--command-timeout S]
//          [--until VAR=VALUE]... [--hold S] [--robot NS=SCENARIO]... [--lola PATH]
// --lockstep drives the blackboard clock with sim time (fbd --clock external): every component
// due at a tick steps before the world moves on, so a scenario and seed give one trajectory.
#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>

#include "fb/blackboard.hpp"
#include "fb/logging.hpp"
#include "fb/usage.hpp"
#include "session.hpp"

namespace {
std::atomic<bool> g_stop{false}; // ends the run cleanly: the CSV and PNG still get written
} // namespace

// NOLINTNEXTLINE(bugprone-exception-escape): only a bug throws here; terminate reports it.
int main(int argc, char **argv) {
  CLI::App app{"fb-sim: a simulated Nao (Simbody + OpenCV) on the blackboard"};
  fb::sim::SessionOptions o;
  o.bb_name = fb::Blackboard::default_name();
  app.add_option("-b,--blackboard", o.bb_name, "blackboard name");
  app.add_option("--scenario", o.scenario, "scenario file (TOML)");
  app.add_option("--model", o.model,
                 "planar (a rigid body on a prescribed walk: fast) or nao (the articulated Nao: "
                 "25 joints, motors, contact); overrides the scenario's")
      ->check(CLI::IsMember({"planar", "nao"}));
  app.add_flag("--realtime", o.realtime, "pace to the wall clock");
  app.add_flag("--lockstep", o.lockstep,
               "drive the blackboard clock with sim time (fbd --clock external)");
  app.add_option("--duration", o.duration, "seconds of sim time (overrides the scenario)");
  app.add_option("--csv", o.csv, "write the trajectory here");
  app.add_option("--png", o.png, "write a top-down picture of the run here");
  app.add_option(
      "--joints-csv", o.joints_csv,
      "--model nao: write the joints (measured, commanded), IMU and FSRs every cycle here");
  app.add_option("--lola", o.lola,
                 "--model nao: serve the Nao's joints, IMU and FSRs on LoLA's socket at this path "
                 "(as the robot serves /tmp/robocup) and take its joint commands from there");
  app.add_option("--robot", o.robots,
                 "NS=SCENARIO: one more robot, its variables under NS/ (nao2/HeadYaw/position), "
                 "in a world of its own that SCENARIO starts; repeatable");
  app.add_flag("--no-camera", o.no_camera, "physics only: publish no frames (for measuring)");
  app.add_option("--command-timeout", o.command_timeout,
                 "treat a walk or head velocity command older than this many seconds of blackboard "
                 "time as a stop (the robot must not walk on when its commander is gone)")
      ->check(CLI::Range(0.01, 3600.0));
  app.add_option("--until", o.until,
                 "stop once VAR=VALUE holds (a string variable, e.g. FollowBall/state=STOP); "
                 "repeated: once all hold at once");
  app.add_option("--hold", o.hold,
                 "with --until: stop once VAR=VALUE has held this many seconds without a break "
                 "(sim/until_at: [time, ball distance, bearing] when it began)")
      ->check(CLI::Range(0.0, 3600.0));
  fb::log::add_level_option(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::usage_error(app, e, "fb-sim");
  }
  std::signal(SIGINT, [](int) { g_stop = true; });
  std::signal(SIGTERM, [](int) { g_stop = true; });
  return fb::sim::run_session(o, g_stop);
}
