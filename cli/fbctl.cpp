// fbctl: see and steer a running followball system from the command line.
// Verb-first like ros2 and halcmd; --json on every read command; one-line errors on stderr.
// Exit status: 0 ok, 1 usage or malformed input, 2 not found, 3 refused, 4 no daemon,
// 5 timeout (wait). The verbs: fbctl_cli.cpp; local (shared memory) and --remote (fb-bridge)
// targets: target.hpp.
#include "fbctl_cli.hpp"

#include "fb/logging.hpp"

// NOLINTNEXTLINE(bugprone-exception-escape): only a bug throws here; terminate reports it.
int main(int argc, char **argv) {
  CLI::App app{"fbctl: see and steer a running followball system.\n"
               "Exit status: 0 ok, 1 usage or malformed input, 2 not found, 3 refused, 4 no "
               "daemon, 5 timeout."};
  fb::cli::Args args;
  fb::cli::add_commands(app, args);
  fb::log::add_level_option(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::cli::usage_failure(app, e, argc, argv);
  }
  return fb::cli::run(app, args);
}
