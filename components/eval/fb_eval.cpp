// fb-eval: the FollowBall evaluation (the library: eval.hpp). Each scenario runs in lockstep with
// every component as its own process; a run succeeds when within 60 s of sim time FollowBall is
// in STOP with the ball <= 0.25 m away and within ±10°, and all of it still holds 2 s later.
//   fb-eval [--profile paper|hard] --random K [--seed S] | --scenario FILE...
//           [--model planar|nao] [--lola] [--component NAME=BINARY]... [--json OUT] [--png OUT]
//           [--trace DIR] [--jobs N]
#include <CLI/CLI.hpp>

#include <cstdio>
#include <fstream>
#include <unistd.h>

#include "eval.hpp"
#include "fb/logging.hpp"
#include "fb/usage.hpp"

using namespace fb::eval;

namespace {

struct Args {
  int random = 0, jobs = 1;
  std::uint64_t seed = 1;
  std::vector<std::string> files, replaced;
  std::string profile = "paper", json_out, png_out, trace, model;
  bool lola = false;
};

void add_options(CLI::App &app, Args &a) {
  auto *ro = app.add_option("--random", a.random, "this many random scenarios of the profile")
                 ->check(CLI::Range(1, 100000));
  app.add_option("--profile", a.profile, "paper (the paper's setting, default) or hard")
      ->check(CLI::IsMember({"paper", "hard"}));
  app.add_option("--seed", a.seed, "seed of the random scenarios");
  app.add_option("--scenario", a.files, "scenario files (TOML, as fb-sim reads them)")
      ->excludes(ro);
  app.add_option("--json", a.json_out, "write the results here");
  app.add_option("--png", a.png_out, "write a time-to-ball histogram here");
  app.add_option("--trace", a.trace, "write each run's trajectory here: NAME.csv and NAME.png");
  app.add_option("--model", a.model,
                 "fb-sim's model of the Nao: planar (fast; the default unless a scenario says) or "
                 "nao (articulated: it stands, and walks once a walking engine drives its joints)")
      ->check(CLI::IsMember({"planar", "nao"}));
  app.add_flag("--lola", a.lola,
               "with the articulated Nao, its joints through LoLA's socket: fb-sim --lola serves "
               "it, fb-lola is the body's backend (the chain that runs on a Nao V6)");
  app.add_option("--component", a.replaced,
                 "NAME=BINARY: run BINARY as the tree's NAME (your own BallPerception, the "
                 "Python one: BallPerception=examples/python/ball_perception.py); repeatable");
  app.add_option("--jobs,-j", a.jobs, "runs at a time (each run is 7 processes in lockstep)")
      ->check(CLI::Range(1, 64));
  fb::log::add_level_option(app);
}

} // namespace

// NOLINTNEXTLINE(bugprone-exception-escape): only a bug throws here; terminate reports it.
int main(int argc, char **argv) {
  CLI::App app{"fb-eval: FollowBall over many scenarios, each in lockstep with every component as "
               "a process"};
  Args a;
  add_options(app, a);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::usage_error(app, e, "fb-eval");
  }
  RunOptions o{.trace_dir = a.trace, .model = a.model, .lola = a.lola};
  for (auto &arg : a.replaced)
    if (std::string why = replace_component(o, arg); !why.empty())
      return std::fprintf(stderr, "%s\n", why.c_str()), 1;
  if (!a.random && a.files.empty())
    return std::fprintf(stderr, "fb-eval: give --random K or --scenario FILE...\n"), 1;
  if (!a.trace.empty() && !writable_dir(a.trace))
    return std::fprintf(stderr, "fb-eval: --trace %s: cannot write there\n", a.trace.c_str()), 1;
  char tmpl[] = "/tmp/fb-eval-XXXXXX";
  std::string dir = mkdtemp(tmpl);
  Profile p = *profile_named(a.profile);
  std::vector<Run> runs = random_runs(p, a.random, a.seed, dir);
  for (auto &f : a.files) {
    auto r = file_run(f);
    if (!r)
      return rmdir(dir.c_str()), 1;
    runs.push_back(*r);
  }
  run_all(runs, dir, o, a.jobs);
  std::string js = results_json(runs, a.seed, p, !a.files.empty(), o.components);
  if (!a.json_out.empty())
    std::ofstream(a.json_out) << js;
  std::printf("%s  ...\n", js.substr(0, js.find("\"categories\"")).c_str());
  if (!a.png_out.empty() && !write_histogram(runs, a.png_out))
    std::fprintf(stderr, "fb-eval: cannot write %s\n", a.png_out.c_str());
  for (auto &r : runs)
    if (r.name.rfind("random_", 0) == 0)
      unlink(r.scenario.c_str());
  rmdir(dir.c_str());
  return 0;
}
