// fb-lola: the Nao V6's body on the blackboard, through LoLA. Connects to LoLA's socket (the
// robot's /tmp/robocup, or fb-sim --model nao --lola PATH), writes every sensor packet into the
// joint-level contract (Joints/*, IMU/*, FSR/*, HeadYaw/position ...: fb/nao/joints.hpp) and
// answers it with the commands on the blackboard (Joints/command and Joints/stiffness, the head's
// velocity or target), stale ones as the standing posture (backend.hpp). A lost socket is
// reported and connected again; fbd's end ends it (exit 4).
//   fb-lola [SOCKET] [-b NAME] [--command-timeout S]
#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>
#include <cstdio>

#include "client.hpp"
#include "fb/logging.hpp"
#include "fb/usage.hpp"

namespace {
std::atomic<bool> g_stop{false};
} // namespace

// NOLINTNEXTLINE(bugprone-exception-escape): only a bug throws here; terminate reports it.
int main(int argc, char **argv) {
  CLI::App app{"fb-lola: the Nao V6's joints, IMU and FSRs on the blackboard through LoLA"};
  std::string bb_name = fb::Blackboard::default_name();
  fb::nao::lola::ClientOptions o;
  app.add_option("socket", o.socket, "LoLA's socket (the robot's: /tmp/robocup)");
  app.add_option("-b,--blackboard", bb_name, "blackboard name");
  app.add_option("--command-timeout", o.backend.command_timeout,
                 "a joint or head command older than this many seconds of blackboard time counts "
                 "as its safe value (the standing posture; the head held)")
      ->check(CLI::Range(0.01, 3600.0));
  fb::log::add_level_option(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::usage_error(app, e, "fb-lola");
  }
  auto bb = fb::Blackboard::attach(bb_name, "fb-lola");
  if (!bb) {
    std::fprintf(stderr, "fb-lola: %s\n", bb.message().c_str());
    return 4;
  }
  std::signal(SIGINT, [](int) { g_stop = true; });
  std::signal(SIGTERM, [](int) { g_stop = true; });
  return fb::nao::lola::run_client(*bb, o, g_stop);
}
