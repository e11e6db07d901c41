// The launch file's writer, beside its parser: what fb-eval, the benchmark and the tests launch
// is written here, each string quoted by TOML's rules (a scenario path with a quote in it once
// broke fb-eval's hand-made file).
#include <sstream>
#include <toml++/toml.h>

#include "launch_file.hpp"

namespace fb::launch {

namespace {

toml::array strings(const std::vector<std::string> &v) {
  toml::array a;
  for (auto &s : v)
    a.push_back(s);
  return a;
}

// A binary or an argument as the parser takes it back: its value is the substituted one, so a
// "${" in it is literal ($${).
std::string literal(const std::string &s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s.compare(i, 2, "${") == 0)
      out += '$';
    out += s[i];
  }
  return out;
}

toml::table entry(const Spec &s) {
  const Spec defaults;
  toml::table t{{"name", s.name}, {"binary", literal(s.binary)}};
  if (!s.args.empty()) {
    toml::array a;
    for (auto &arg : s.args)
      a.push_back(literal(arg));
    t.insert("args", std::move(a));
  }
  if (!s.remap.empty()) {
    toml::table r;
    for (auto &[from, to] : s.remap)
      r.insert(from, to);
    r.is_inline(true);
    t.insert("remap", std::move(r));
  }
  if (s.freq > 0)
    t.insert("freq", s.freq);
  if (!s.params.empty()) {
    toml::table p;
    for (auto &[k, v] : s.params) {
      if (auto *b = std::get_if<bool>(&v))
        p.insert(k, *b);
      else if (auto *i = std::get_if<std::int64_t>(&v))
        p.insert(k, *i);
      else if (auto *d = std::get_if<double>(&v))
        p.insert(k, *d);
    }
    p.is_inline(true);
    t.insert("params", std::move(p));
  }
  if (s.restart != defaults.restart)
    t.insert("restart", s.restart);
  if (s.max_restarts != defaults.max_restarts)
    t.insert("max_restarts", s.max_restarts);
  if (s.restart_window_s != defaults.restart_window_s)
    t.insert("restart_window", s.restart_window_s);
  if (!s.cpus.empty()) {
    toml::array a;
    for (int c : s.cpus)
      a.push_back(c);
    t.insert("cpus", std::move(a));
  }
  if (s.priority)
    t.insert("priority", s.priority);
  if (s.required)
    t.insert("required", true);
  if (s.optional)
    t.insert("optional", true);
  if (!s.log_level.empty())
    t.insert("log_level", s.log_level);
  return t;
}

} // namespace

std::string write_launch(const Config &c) {
  toml::table root;
  if (!c.roots.empty())
    root.insert("activate", strings(c.roots));
  if (!c.log_level.empty())
    root.insert("log_level", c.log_level);
  toml::table bb;
  if (!c.name.empty())
    bb.insert("name", c.name);
  if (c.capacity)
    bb.insert("capacity", *c.capacity);
  if (!c.pools.empty())
    bb.insert("pools", strings(c.pools));
  if (c.clock != "wall")
    bb.insert("clock", c.clock);
  if (!bb.empty())
    root.insert("blackboard", std::move(bb));
  toml::array comps, procs;
  for (auto &s : c.procs)
    (s.component ? comps : procs).push_back(entry(s));
  if (!comps.empty())
    root.insert("component", std::move(comps));
  if (!procs.empty())
    root.insert("process", std::move(procs));
  std::ostringstream o;
  o << toml::toml_formatter(root) << "\n";
  return o.str();
}

std::vector<Spec> followball_components() {
  std::vector<Spec> out;
  for (auto [name, binary] : {std::pair{"BallPerception", "fb-ballperception"},
                              {"Head", "fb-head"},
                              {"Turn", "fb-turn"},
                              {"GoStraight", "fb-gostraight"},
                              {"FollowBall", "fb-followball"}}) {
    Spec s;
    s.name = name, s.binary = binary;
    out.push_back(std::move(s));
  }
  return out;
}

Config followball_tree(bool external_clock, bool activate) {
  Config c;
  if (activate)
    c.roots = {"FollowBall"};
  if (external_clock)
    c.clock = "external";
  c.procs = followball_components();
  return c;
}

} // namespace fb::launch
