// fb-web: the live monitor and Foxglove endpoint of one blackboard (fb/web.hpp, web/src/).
#include <CLI/CLI.hpp>

#include <csignal>

#include "fb/blackboard.hpp"
#include "fb/logging.hpp"
#include "fb/usage.hpp"
#include "fb/web.hpp"

namespace {
std::atomic<bool> g_stop{false};
}

// NOLINTNEXTLINE(bugprone-exception-escape): only a bug throws here; terminate reports it.
int main(int argc, char **argv) {
  CLI::App app{"fb-web: the robot's mind live in a browser, and a Foxglove WebSocket endpoint"};
  fb::web::Config c;
  c.bb_name = fb::Blackboard::default_name();
  app.add_option("-b,--blackboard", c.bb_name, "the blackboard to show");
  app.add_option("--port", c.port, "HTTP and WebSocket port of the page (0: any free one)")
      ->check(CLI::Range(0, 65535));
  app.add_option("--bind", c.bind, "address to listen on (0.0.0.0: every interface)");
  app.add_option("--allow-write", c.allow,
                 "what clients may change: VERB:COMPONENT (activate, deactivate, modulate), "
                 "connect:DST, disconnect:DST, or a variable's name; globs; default nothing");
  app.add_option("--foxglove-port", c.foxglove_port,
                 "also serve the Foxglove WebSocket protocol on this port (0: any free one)")
      ->check(CLI::Range(0, 65535));
  app.add_option("--rate", c.var_hz, "updates a second per client, at most")
      ->check(CLI::Range(0.5, 200.0));
  app.add_option("--image-hz", c.image_hz, "camera frames a second, at most")
      ->check(CLI::Range(0.1, 60.0));
  app.add_option("--jpeg-quality", c.quality, "JPEG quality of the camera, 1..100")
      ->check(CLI::Range(1, 100));
  app.add_option("--allow-origin", c.allow_origins,
                 "a browser origin besides the page's own that may connect, e.g. "
                 "https://app.foxglove.dev (exact match)");
  app.add_option("--token", c.token,
                 "steering needs ?token=T on the URL (default: none on loopback, a random one "
                 "printed at start when bound beyond it)");
  fb::log::add_level_option(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::usage_error(app, e, "fb-web");
  }
  std::signal(SIGINT, [](int) { g_stop = true; });
  std::signal(SIGTERM, [](int) { g_stop = true; });
  std::signal(SIGPIPE, SIG_IGN); // a browser that vanished is a closed socket, not a death
  return fb::web::run(c, g_stop);
}
