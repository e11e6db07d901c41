// The tools' command-line helpers. usage_error: one line for a usage error, naming the bad token,
// and exit status 1 (every followball tool's contract); --help still prints the help. Header-only
// and templated, so the library does not depend on the option parser (CLI11) the tools use:
//   try { app.parse(argc, argv); } catch (const CLI::ParseError &e) { return fb::usage_error(app,
//   e, "fb-sim"); }
// did_you_mean: the suggestion every "unknown NAME" line ends with, so a typo is one look away.
#pragma once

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

namespace fb {

template <class App, class ParseError>
int usage_error(App &app, const ParseError &e, const char *prog) {
  if (e.get_exit_code() == 0)
    return app.exit(e); // --help, --version
  std::fprintf(stderr, "%s: %s (see %s --help)\n", prog, e.what(), prog);
  return 1;
}

// Edit distance (insert, delete, substitute, swap of neighbours), case folded: "kp_pann" is one
// from "kp_pan", "FOllowBall" none from "FollowBall".
inline std::size_t edit_distance(std::string_view a, std::string_view b) {
  auto low = [](char c) { return char(std::tolower(static_cast<unsigned char>(c))); };
  std::vector<std::vector<std::size_t>> d(a.size() + 1, std::vector<std::size_t>(b.size() + 1));
  for (std::size_t i = 0; i <= a.size(); ++i)
    d[i][0] = i;
  for (std::size_t j = 0; j <= b.size(); ++j)
    d[0][j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i)
    for (std::size_t j = 1; j <= b.size(); ++j) {
      std::size_t sub = low(a[i - 1]) == low(b[j - 1]) ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + sub});
      if (i > 1 && j > 1 && low(a[i - 1]) == low(b[j - 2]) && low(a[i - 2]) == low(b[j - 1]))
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[a.size()][b.size()];
}

// " (did you mean 'X'?)" for the nearest candidate within a third of the name's length (at least
// 1, at most 3 edits), or "" when none is that near: a suggestion far off is noise.
inline std::string did_you_mean(std::string_view name, const std::vector<std::string> &candidates) {
  std::size_t limit = std::clamp<std::size_t>(name.size() / 3, 1, 3), best = limit + 1;
  const std::string *pick = nullptr;
  for (auto &c : candidates)
    if (std::size_t e = edit_distance(name, c); e < best && c != name)
      best = e, pick = &c;
  return pick ? " (did you mean '" + *pick + "'?)" : "";
}

} // namespace fb
