// fb-bridge: a local blackboard on Cyclone DDS (followball.idl is the interface; the logic is
// fb::bridge::Bridge, bridge.hpp, on a CycloneTransport).
//   fb-bridge -b NAME [--domain D] [--loopback] [--security DIR] [--ros2 [GLOB...]] [--publish
//   GLOB[@HZ]]...
//   [--subscribe GLOB]...
//             [--mirror GLOB[@HZ]]... [--allow-write GLOB]... [--image jpeg|raw] [--jpeg-quality Q]
//             [--image-hz HZ]
#include <CLI/CLI.hpp>

#include <csignal>
#include <cstdio>

#include "bridge.hpp"
#include "cyclone_transport.hpp"
#include "fb/logging.hpp"
#include "fb/usage.hpp"

using namespace fb;
using namespace fb::bridge;

namespace {

std::atomic<bool> g_stop{false};

struct Options {
  Config cfg;
  dds::Options dds;
  std::vector<std::string> pub, sub, mir, ros2;
  std::string image = "jpeg";
};

void add_options(CLI::App &app, Options &o) {
  app.add_option("-b,--blackboard", o.cfg.bb_name, "the local blackboard");
  app.add_option("--domain", o.dds.domain, "DDS domain id")->check(CLI::Range(0, 230));
  app.add_flag("--loopback", o.dds.loopback,
               "use the shipped loopback configuration (127.0.0.1, no multicast)");
  app.add_option("--security", o.dds.security,
                 "DDS Security: this member's folder from scripts/dds-security");
  app.add_option("--ros2", o.ros2,
                 "also as ROS 2 topics rt/<blackboard>/<name>: the published variables matching "
                 "these globs (none given: all)")
      ->expected(0, 1 << 16);
  app.add_option("--publish", o.pub, "send changes of matching variables; GLOB@HZ caps the rate");
  app.add_option("--subscribe", o.sub,
                 "take in matching variables from other bridges (needs --allow-write)");
  app.add_option("--mirror", o.mir, "both --publish and --subscribe");
  app.add_option("--allow-write", o.cfg.allow,
                 "names (and VERB:TARGET commands) the network may write here");
  app.add_option("--max-remote-vars", o.cfg.max_remote_vars,
                 "at most this many variables created here from the network (256)")
      ->check(CLI::Range(0, 1 << 20));
  app.add_option("--image", o.image, "how images travel: jpeg or raw")
      ->check(CLI::IsMember({"jpeg", "raw"}));
  app.add_option("--jpeg-quality", o.cfg.quality, "JPEG quality, 1..100")
      ->check(CLI::Range(1, 100));
  app.add_option("--image-hz", o.cfg.image_hz, "rate cap of images without their own @HZ")
      ->check(CLI::Range(0.1, 1000.0));
}

// The patterns into cfg; false after one line naming the bad one.
bool take_patterns(Options &o) {
  o.cfg.jpeg = o.image == "jpeg";
  std::string err;
  for (auto [list, opt] : {std::pair{&o.pub, "--publish"}, std::pair{&o.sub, "--subscribe"},
                           std::pair{&o.mir, "--mirror"}})
    for (auto &s : *list) {
      Pattern p;
      if (!parse_pattern(opt, s, p, err)) {
        std::fprintf(stderr, "fb-bridge: %s\n", err.c_str());
        return false;
      }
      if (list != &o.sub)
        o.cfg.publish.push_back(p);
      if (list != &o.pub)
        o.cfg.subscribe.push_back(p);
    }
  if (!o.cfg.subscribe.empty() && o.cfg.allow.empty())
    std::fprintf(stderr,
                 "fb-bridge: warning: --subscribe/--mirror without --allow-write: every sample "
                 "taken from the network will be rejected (add --allow-write GLOB)\n");
  return true;
}

std::string listed(const std::vector<Pattern> &ps) {
  std::string s;
  for (auto &p : ps)
    s += " " + p.glob + (p.max_hz > 0 ? "@" + std::to_string(p.max_hz) : "");
  return s.empty() ? " (none)" : s;
}

} // namespace

// NOLINTNEXTLINE(bugprone-exception-escape): only a bug throws here; terminate reports it.
int main(int argc, char **argv) {
  CLI::App app{
      "fb-bridge: a blackboard on Cyclone DDS (remote monitoring, components on another machine)"};
  Options o;
  o.cfg.bb_name = Blackboard::default_name();
  add_options(app, o);
  fb::log::add_level_option(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::usage_error(app, e, "fb-bridge");
  }
  if (!take_patterns(o))
    return 1;
  std::signal(SIGINT, [](int) { g_stop = true; });
  std::signal(SIGTERM, [](int) { g_stop = true; });
  auto bb = Blackboard::attach(o.cfg.bb_name, "fb-bridge");
  if (!bb) {
    std::fprintf(stderr, "fb-bridge: %s\n", bb.message().c_str());
    return 4;
  }
  // --ros2 alone (CLI11 gives it one empty value): every published variable.
  std::erase(o.ros2, std::string());
  if (app.count("--ros2") && o.ros2.empty())
    o.ros2 = {"*"};
  o.cfg.ros2 = !o.ros2.empty();
  std::string allow;
  for (auto &a : o.cfg.allow)
    allow += " " + a;
  // fbd gone (4): the bridge again on the next fbd of the name, until a signal. Each run its own
  // origin: the new blackboard's seqs start again at 1, which peers would take for resends.
  for (int run = 0;; ++run) {
    auto net = CycloneTransport::open(o.dds, o.cfg.bb_name, o.ros2, !o.cfg.subscribe.empty());
    if (!net) {
      std::fprintf(stderr, "fb-bridge: %s\n", net.message().c_str());
      return 1;
    }
    std::fprintf(
        stderr,
        "fb-bridge: blackboard '%s' on DDS domain %u%s; publish%s; subscribe%s; allow-write%s\n",
        o.cfg.bb_name.c_str(), o.dds.domain, o.dds.loopback ? " (loopback)" : "",
        listed(o.cfg.publish).c_str(), listed(o.cfg.subscribe).c_str(),
        allow.empty() ? " (none)" : allow.c_str());
    std::string origin = dds::origin_id(o.cfg.bb_name);
    if (run)
      origin = origin.substr(0, 56) + "~" + std::to_string(run);
    Bridge br(o.cfg, std::move(*bb), **net, origin);
    int rc = br.run(g_stop);
    net->reset(); // the participant goes first: no listener can run on the bridge after this
    if (rc != 4 || g_stop)
      return rc;
    std::fprintf(stderr, "fb-bridge: waiting for an fbd of '%s' to come back\n",
                 o.cfg.bb_name.c_str());
    if (bb = Blackboard::attach_when_up(o.cfg.bb_name, "fb-bridge", g_stop); !bb)
      return g_stop ? 0 : 4;
    std::fprintf(stderr, "fb-bridge: fbd of '%s' is back\n", o.cfg.bb_name.c_str());
  }
}
