#include "fbctl_cli.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <unistd.h>

#include "fb/blackboard.hpp"
#include "fb/usage.hpp"
#include "fbctl_common.hpp"
#include "target.hpp"

namespace fb::cli {

namespace {

void json_flag(CLI::App *c) {
  c->add_flag("--json", ctx().json, "machine-readable output");
}

void add_variable_commands(CLI::App &app, Args &a) {
  auto *ls = app.add_subcommand("ls", "list variables: type, value, age, writer");
  ls->add_option("GLOB", a.glob, "name pattern, e.g. 'BallPerception/*'");
  ls->add_flag("-l,--long", a.lng, "also measure each variable's write rate (0.25 s)");
  json_flag(ls);
  auto *get = app.add_subcommand("get", "print values, one line per name");
  get->add_option("NAME", a.names, "variables")->required();
  get->add_flag("-l,--long", a.lng, "add type, seq, stamp and writer");
  get->add_option("--out", a.out, "write an image blob as PNG to this file");
  json_flag(get);
  auto *set = app.add_subcommand("set", "write a variable (a new one only with --declare)");
  set->add_option("NAME", a.one, "variable")->required();
  set->add_option("VALUE", a.value, "value; vectors as a JSON array")->required();
  set->add_option("--type", a.type, "bool, int, double, string or vector");
  set->add_flag("--force", a.force,
                "write an actuator's command although a component holds it (logged by fbd)");
  set->add_flag("--declare", a.declare,
                "create it (with the value's type, or --type) if it does not exist: without, a "
                "misspelt name is an error, not a new variable");
  auto *rm = app.add_subcommand("rm", "remove a variable (only its owner may, while it lives)");
  rm->add_option("NAME", a.one, "variable")->required();
  rm->add_flag("--force", a.force, "remove it past its owner, as an operator (said on stderr)");
  auto *wat = app.add_subcommand("watch", "print on change");
  wat->add_option("NAME", a.names, "variables")->required();
  wat->add_option("--hz", a.hz, "at most this many lines per second");
  wat->add_option("--count", a.count, "stop after this many lines");
  json_flag(wat);
  auto *hzc = app.add_subcommand("hz", "rate and period statistics of a variable's writes");
  hzc->add_option("NAME", a.one, "variable")->required();
  hzc->add_option("--window", a.window, "periods in the window")->check(CLI::Range(2, 100000));
  hzc->add_option("--duration", a.duration, "measure this long, print once, exit");
  json_flag(hzc);
  auto *wai = app.add_subcommand("wait", "block until a condition holds (for scripts)");
  wai->add_option("NAME", a.one, "variable")->required();
  wai->add_option("--until", a.until, "'changed', or OP VALUE with OP in > >= < <= == !=")
      ->required();
  wai->add_option("--timeout", a.timeout, "seconds; exit 5 when it passes");
  json_flag(wai);
}

void add_component_commands(CLI::App &app, Args &a) {
  auto *ps = app.add_subcommand("ps", "components and processes: state, rates, jitter, actuators");
  json_flag(ps);
  auto *tree = app.add_subcommand("tree", "the activation tree: who activated whom");
  tree->add_flag("--watch", a.watch, "redraw twice a second");
  json_flag(tree);
  json_flag(
      app.add_subcommand("order", "the step order within a lockstep tick: who steps after whom"));
  auto *info = app.add_subcommand("info", "a component's contract and current parameters");
  info->add_option("COMPONENT", a.comp)->required();
  json_flag(info);
  auto *act = app.add_subcommand("activate", "activate a component (held by the operator 'fbctl')");
  act->add_option("COMPONENT", a.comp)->required();
  a.freq_opt = act->add_option("--freq", a.freq, "step frequency, Hz");
  a.period_opt = act->add_option("--period", a.period, "step period, ms")->excludes(a.freq_opt);
  act->add_option("PARAM=VALUE", a.kvs, "parameters");
  auto *dea = app.add_subcommand(
      "deactivate", "drop fbctl's hold on a component (it stops when nobody else holds it)");
  dea->add_option("COMPONENT", a.comp)->required();
  dea->add_flag("--force", a.force, "drop every hold (fb-launch's, a parent's): it stops");
  auto *mod = app.add_subcommand("modulate", "change parameters (freq included) of a component");
  mod->add_option("COMPONENT", a.comp)->required();
  mod->add_option("PARAM=VALUE", a.kvs, "parameters")->required();
}

void add_board_commands(CLI::App &app, Args &a) {
  auto *con = app.add_subcommand("connect", "make reads of DST return gain*SRC+offset");
  con->add_option("SRC", a.src)->required();
  con->add_option("DST", a.dst)->required();
  con->add_option("--gain", a.gain);
  con->add_option("--offset", a.offset);
  auto *dis = app.add_subcommand("disconnect", "remove DST's link");
  dis->add_option("DST", a.dst)->required();
  dis->add_flag("--force", a.force, "also when DST is an active component's");
  json_flag(app.add_subcommand("links", "list links"));
  auto *dmp = app.add_subcommand("dump", "parameters, variables and links as JSON (to a file)");
  dmp->add_option("GLOB", a.glob);
  auto *lod = app.add_subcommand("load", "load a dump: all or nothing");
  lod->add_option("FILE", a.file)->required();
  json_flag(app.add_subcommand("daemon", "the blackboard: capacity, use, pools, clock, uptime"));
  auto *log = app.add_subcommand("log", "the log lines of every process (oldest first)");
  log->add_option("NAME", a.one, "only these writers (a glob, e.g. 'Ball*')");
  log->add_flag("-f,--follow", a.follow, "wait for new lines (across fbd restarts)");
  log->add_option("--level", a.level, "the least level shown: debug, info, warn, error, fatal");
  log->add_option("--count", a.count, "stop after this many lines");
  json_flag(log);
  // ros2 bag's verbs under the one tool: fb-record and fb-replay on this blackboard, all their
  // options passed on (fbctl record --help is theirs); and the live monitor, fb-web.
  for (auto [verb, what] :
       {std::pair{"record", "record to MCAP (fb-record -b BB ARGS...)"},
        std::pair{"replay", "replay an MCAP recording (fb-replay -b BB ARGS...)"},
        std::pair{"web", "serve the live monitor (fb-web -b BB ARGS...)"}})
    app.add_subcommand(verb, what)->prefix_command()->set_help_flag();
}

// An explicit --freq or --period must be positive: 0 would silently mean "keep".
double rate_of(const Args &a) {
  bool has_freq = a.freq_opt && a.freq_opt->count() > 0;
  bool has_period = a.period_opt && a.period_opt->count() > 0;
  if (has_freq && !(a.freq > 0))
    fail(1, "bad --freq '" + to_string(Value{a.freq}) + "': expected Hz > 0");
  if (has_period && !(a.period > 0))
    fail(1, "bad --period '" + to_string(Value{a.period}) + "': expected milliseconds > 0");
  return a.period > 0 ? 1000.0 / a.period : a.freq;
}

void dispatch(Target &t, const std::string &verb, const Args &a) {
  static const std::map<std::string, std::function<void(Target &, const Args &)>> verbs = {
      {"ls", [](Target &t, const Args &a) { t.ls(a.glob, a.lng); }},
      {"get", [](Target &t, const Args &a) { t.get(a.names, a.lng, a.out); }},
      {"set", [](Target &t, const Args &a) { t.set(a.one, a.value, a.type, a.force, a.declare); }},
      {"rm", [](Target &t, const Args &a) { t.remove(a.one, a.force); }},
      {"watch", [](Target &t, const Args &a) { t.watch(a.names, a.hz, a.count); }},
      {"hz", [](Target &t, const Args &a) { t.hz(a.one, a.window, a.duration); }},
      {"wait", [](Target &t, const Args &a) { t.wait(a.one, a.until, a.timeout); }},
      {"ps", [](Target &t, const Args &) { t.ps(); }},
      {"tree", [](Target &t, const Args &a) { t.tree(a.watch); }},
      {"order", [](Target &t, const Args &) { t.order(); }},
      {"info", [](Target &t, const Args &a) { t.info(a.comp); }},
      {"activate", [](Target &t, const Args &a) { t.activate(a.comp, a.kvs, rate_of(a)); }},
      {"deactivate", [](Target &t, const Args &a) { t.deactivate(a.comp, a.force); }},
      {"modulate", [](Target &t, const Args &a) { t.modulate(a.comp, a.kvs); }},
      {"connect", [](Target &t, const Args &a) { t.connect(a.src, a.dst, a.gain, a.offset); }},
      {"disconnect", [](Target &t, const Args &a) { t.disconnect(a.dst, a.force); }},
      {"links", [](Target &t, const Args &) { t.links(); }},
      {"dump", [](Target &t, const Args &a) { t.dump(a.glob); }},
      {"load", [](Target &t, const Args &a) { t.load(a.file); }},
      {"daemon", [](Target &t, const Args &) { t.daemon(); }},
      {"log", [](Target &t, const Args &a) { t.log(a.one, a.level, a.follow, a.count); }},
  };
  verbs.at(verb)(t, a);
}

} // namespace

void add_commands(CLI::App &app, Args &a) {
  app.require_subcommand(1);
  ctx().bb = Blackboard::default_name();
  app.add_option("-b,--blackboard", ctx().bb,
                 "blackboard name (default $FB_BLACKBOARD or 'default')");
  app.add_flag("--remote", ctx().remote,
               "through fb-bridge over DDS, no shared memory (ls get watch ps tree set activate "
               "deactivate modulate connect disconnect)");
  app.add_option("--domain", ctx().domain, "DDS domain id (with --remote)")
      ->check(CLI::Range(0, 230));
  app.add_flag("--loopback", ctx().loopback,
               "the shipped loopback DDS configuration (with --remote)");
  app.add_option("--security", ctx().security,
                 "DDS Security: this member's folder from scripts/dds-security (with --remote)");
  add_variable_commands(app, a);
  add_component_commands(app, a);
  add_board_commands(app, a);
}

int usage_failure(CLI::App &app, const CLI::ParseError &e, int argc, char **argv) {
  if (e.get_exit_code() == 0)
    return app.exit(e); // --help
  std::string what = e.what();
  for (int i = 1; i < argc && what.find("subcommand is required") != std::string::npos; ++i) {
    std::string w = argv[i]; // name the word that is not a command, if that is the trouble
    if (w == "-b" || w == "--blackboard" || w == "--domain")
      ++i;
    if (w.empty() || w[0] == '-')
      continue;
    bool known = false;
    std::vector<std::string> verbs;
    for (auto *sc : app.get_subcommands({}))
      known |= sc->get_name() == w, verbs.push_back(sc->get_name());
    if (!known)
      what = "unknown command '" + w + "'" + did_you_mean(w, verbs);
    break;
  }
  std::fprintf(stderr, "fbctl: %s (see fbctl --help)\n", what.c_str());
  return 1;
}

// fbctl record|replay|web ARGS: becomes fb-record|fb-replay|fb-web -b BB ARGS (the sibling).
int exec_sibling(const std::string &verb, std::vector<std::string> rest) {
  if (ctx().remote) {
    std::fprintf(stderr, "fbctl: %s works on the local blackboard only (no --remote)\n",
                 verb.c_str());
    return 1;
  }
  std::string exe = self_dir() + "/fb-" + verb;
  std::vector<std::string> argv{exe, "-b", ctx().bb};
  argv.insert(argv.end(), rest.begin(), rest.end());
  std::vector<char *> av;
  av.reserve(argv.size() + 1);
  for (auto &s : argv)
    av.push_back(s.data());
  av.push_back(nullptr);
  execv(exe.c_str(), av.data());
  std::fprintf(stderr, "fbctl: %s: cannot run %s: %s\n", verb.c_str(), exe.c_str(),
               std::strerror(errno));
  return 1;
}

int run(CLI::App &app, const Args &a) {
  auto *sub = app.get_subcommands().at(0);
  if (sub->get_name() == "record" || sub->get_name() == "replay" || sub->get_name() == "web")
    return exec_sibling(sub->get_name(), sub->remaining());
  try {
    auto target = ctx().remote ? remote_target() : local_target();
    dispatch(*target, app.get_subcommands().at(0)->get_name(), a);
  } catch (const Fail &f) {
    std::fprintf(stderr, "fbctl: %s\n", f.msg.c_str());
    return f.code;
  }
  return 0;
}

} // namespace fb::cli
