// fbctl's command line: the verbs and their options (CLI11), and running the parsed verb against
// the local or the remote Target.
#pragma once

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

namespace fb::cli {

// What the command line said, filled by CLI11 while it parses.
struct Args {
  std::string glob, type, until, out, src, dst, file, comp, value, one, level;
  std::vector<std::string> names, kvs;
  bool lng = false, watch = false, force = false, declare = false, follow = false;
  double hz = 0, timeout = 0, freq = 0, period = 0, gain = 1, offset = 0, duration = 0;
  int count = 0, window = 100;
  CLI::Option *freq_opt = nullptr, *period_opt = nullptr; // given at all? (0 is refused)
};

// The global options (into ctx()) and every verb (into a).
void add_commands(CLI::App &app, Args &a);
// A parse error as one line naming the bad token (CLI11 prints two): 1, or 0 for --help.
int usage_failure(CLI::App &app, const CLI::ParseError &e, int argc, char **argv);
// Runs the parsed verb; the exit status (0, or a Fail's code after its line on stderr).
int run(CLI::App &app, const Args &a);

} // namespace fb::cli
