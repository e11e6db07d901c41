// One line for a command-line usage error, naming the bad token, and exit status 1 (every
// followball tool's contract); --help still prints the help. Header-only and templated, so the
// library does not depend on the option parser (CLI11) the tools use:
//   try { app.parse(argc, argv); } catch (const CLI::ParseError &e) { return fb::usage_error(app,
//   e, "fb-sim"); }
#pragma once

#include <cstdio>

namespace fb {

template <class App, class ParseError>
int usage_error(App &app, const ParseError &e, const char *prog) {
  if (e.get_exit_code() == 0)
    return app.exit(e); // --help, --version
  std::fprintf(stderr, "%s: %s (see %s --help)\n", prog, e.what(), prog);
  return 1;
}

} // namespace fb
