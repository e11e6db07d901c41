#include "launch_file.hpp"

#include "fb/log.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <sys/stat.h>
#include <toml++/toml.h>
#include <unistd.h>

#include "fb/os.hpp"
#include "fb/usage.hpp"

namespace fb::launch {

namespace {

// Raised inside the parse (toml++ itself throws), caught at parse_launch: nothing beyond it.
struct BadFile {
  std::string msg;
};

bool plain_name(const std::string &n, std::size_t max) {
  if (n.empty() || n.size() > max)
    return false;
  for (char ch : n)
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '.' || ch == '-'))
      return false;
  return true;
}

// The pool syntax fbd takes (--pool SIZE:COUNT), checked here so fbd never starts on a bad one.
bool pool_ok(const std::string &p) {
  auto colon = p.find(':');
  if (colon == std::string::npos || colon == 0)
    return false;
  char *end = nullptr;
  errno = 0;
  unsigned long long size = std::strtoull(p.c_str(), &end, 10);
  std::string suf(const_cast<const char *>(end), p.c_str() + colon);
  if (end == p.c_str() || errno)
    return false;
  if (suf == "K" || suf == "k" || suf == "KiB")
    size <<= 10;
  else if (suf == "M" || suf == "MiB")
    size <<= 20;
  else if (!(suf.empty() || suf == "B"))
    return false;
  std::string cnt = p.substr(colon + 1);
  unsigned long count = std::strtoul(cnt.c_str(), &end, 10);
  return size >= 1 && size <= (1ull << 30) && !cnt.empty() && !*end && count >= 1 &&
         count <= 65536 && cnt.find_first_not_of("0123456789") == std::string::npos;
}

std::string where(const std::string &file, const toml::node &n) {
  return file + ":" + std::to_string(n.source().begin.line);
}

[[noreturn]] void bad(const std::string &file, const toml::node &n, const std::string &key,
                      const std::string &expected) {
  throw BadFile{where(file, n) + ": key '" + key + "': expected " + expected};
}

void only_keys(const std::string &file, const toml::table &t, const std::string &ctx,
               std::initializer_list<const char *> allowed) {
  for (auto &[k, v] : t) {
    bool ok = false;
    for (auto *a : allowed)
      ok |= k.str() == a;
    if (!ok) {
      std::string list;
      for (auto *a : allowed)
        list += (list.empty() ? "" : ", ") + std::string(a);
      throw BadFile{where(file, v) + ": unknown key '" + ctx + std::string(k.str()) +
                    "' (expected one of: " + list + ")"};
    }
  }
}

std::string get_string(const std::string &file, const toml::table &t, const char *k,
                       const std::string &ctx, bool required, std::string def = {}) {
  const toml::node *n = t.get(k);
  if (!n) {
    if (required)
      throw BadFile{where(file, t) + ": missing key '" + ctx + k + "' (a string)"};
    return def;
  }
  if (!n->is_string() || n->as_string()->get().empty())
    bad(file, *n, ctx + k, "a non-empty string");
  return n->as_string()->get();
}

std::vector<std::string> get_strings(const std::string &file, const toml::table &t, const char *k,
                                     const std::string &ctx) {
  std::vector<std::string> out;
  const toml::node *n = t.get(k);
  if (!n)
    return out;
  if (!n->is_array())
    bad(file, *n, ctx + k, "an array of strings");
  for (auto &e : *n->as_array()) {
    if (!e.is_string())
      bad(file, e, ctx + k, "an array of strings");
    out.push_back(e.as_string()->get());
  }
  return out;
}

// ${launch_dir}, ${share} and ${run_dir} in S (the value of KEY at node N) replaced, and $${ as
// a literal ${ (a shell snippet's own variable); any other "${" is an error naming it, so a
// typo never reaches a process as a literal path.
std::string substitute(const std::string &file, const toml::node &n, const std::string &key,
                       const std::string &s, const Places &p, Config &c) {
  std::string out;
  for (std::size_t i = 0; i < s.size();) {
    std::size_t at = s.find("${", i);
    if (at == std::string::npos) {
      out += s.substr(i);
      break;
    }
    out += s.substr(i, at - i);
    if (at > i && s[at - 1] == '$') { // $${: a literal ${ (out already ends with its first $)
      out += '{';
      i = at + 2;
      continue;
    }
    std::size_t end = s.find('}', at);
    if (end == std::string::npos)
      bad(file, n, key, "'}' closing the '${' in '" + s + "'");
    std::string var = s.substr(at + 2, end - at - 2);
    if (var == "launch_dir")
      out += c.dir;
    else if (var == "share")
      out += p.share;
    else if (var == "run_dir")
      out += p.run_dir, c.uses_run_dir = true;
    else
      bad(file, n, key,
          "${launch_dir}, ${share} or ${run_dir}, not '${" + var + "}'" +
              did_you_mean(var, {"launch_dir", "share", "run_dir"}));
    i = end + 1;
  }
  return out;
}

// The entry's binary and args with their substitutions; a relative path is the file's folder's.
void locate(const std::string &file, const toml::table &t, const std::string &ctx, const Places &p,
            Config &c, Spec &s) {
  s.binary = substitute(file, *t.get("binary"), ctx + "binary", s.binary, p, c);
  if (s.binary.find('/') != std::string::npos && s.binary.front() != '/')
    s.binary = c.dir + "/" + s.binary;
  for (std::size_t i = 0; i < s.args.size(); ++i)
    s.args[i] = substitute(file, *t.get("args")->as_array()->get(i), ctx + "args", s.args[i], p, c);
}

// The [blackboard] table: the fbd settings, checked as fbd would check them.

// remap = { FROM = "TO", ... }: each FROM and TO a variable name (fb/types.hpp's rule).
std::vector<std::pair<std::string, std::string>>
get_remap(const std::string &file, const toml::node &n, const std::string &key) {
  if (!n.is_table())
    bad(file, n, key, "a table { FROM = \"TO\" } of names");
  std::vector<std::pair<std::string, std::string>> out;
  for (auto &[k, v] : *n.as_table()) {
    std::string from(k.str());
    if (!v.is_string() || !validate_name(from) || !validate_name(v.as_string()->get()))
      bad(file, v, key + "." + from,
          "a name for a name, both of [A-Za-z0-9_.-] parts joined by '/' (Turn = \"Turn2\")");
    out.emplace_back(from, v.as_string()->get());
  }
  return out;
}
void parse_blackboard(const std::string &file, const toml::node &bbn_ref, Config &c) {
  const toml::node *bbn = &bbn_ref;
  if (!bbn->is_table())
    bad(file, *bbn, "blackboard", "a table");
  auto &t = *bbn->as_table();
  only_keys(file, t, "blackboard.", {"name", "capacity", "pools", "clock"});
  c.name = get_string(file, t, "name", "blackboard.", false);
  if (!c.name.empty() && !plain_name(c.name, 64))
    bad(file, *t.get("name"), "blackboard.name", "1-64 chars of [A-Za-z0-9_.-]");
  if (auto *cap = t.get("capacity")) {
    if (!cap->is_integer() || cap->as_integer()->get() < 1 || cap->as_integer()->get() > (1 << 20))
      bad(file, *cap, "blackboard.capacity", "an integer in [1, 1048576]");
    c.capacity = cap->as_integer()->get();
  }
  c.pools = get_strings(file, t, "pools", "blackboard.");
  if (c.pools.size() > 8)
    bad(file, *t.get("pools"), "blackboard.pools", "at most 8 pools");
  for (auto &p : c.pools)
    if (!pool_ok(p))
      bad(file, *t.get("pools"), "blackboard.pools",
          "\"SIZE:COUNT\" entries, SIZE 1..1G bytes (K/M allowed), COUNT 1..65536 ('" + p +
              "' is not)");
  c.clock = get_string(file, t, "clock", "blackboard.", false, "wall");
  if (c.clock != "wall" && c.clock != "external")
    bad(file, *t.get("clock"), "blackboard.clock", "\"wall\" or \"external\"");
}

// cpus = [...] and priority = N of a [[component]] or [[process]] table.
void placement(const std::string &file, const toml::table &t, const std::string &ctx, Spec &s) {
  if (auto *c = t.get("cpus")) {
    if (!c->is_array())
      bad(file, *c, ctx + "cpus", "an array of CPU numbers in [0, 1023]");
    for (auto &n : *c->as_array()) {
      if (!n.is_integer() || n.as_integer()->get() < 0 || n.as_integer()->get() > 1023)
        bad(file, n, ctx + "cpus", "an array of CPU numbers in [0, 1023]");
      s.cpus.push_back(int(n.as_integer()->get()));
    }
  }
  if (auto *r = t.get("priority")) {
    if (!r->is_integer() || r->as_integer()->get() < 1 || r->as_integer()->get() > 99)
      bad(file, *r, ctx + "priority", "a SCHED_FIFO priority, an integer in [1, 99]");
    s.priority = int(r->as_integer()->get());
  }
}

// log_level = "warn": a level's name (fb/log.hpp), kept as its canonical name; "" if absent.
std::string get_log_level(const std::string &file, const toml::table &t, const std::string &ctx) {
  auto *n = t.get("log_level");
  if (!n)
    return {};
  auto l = n->is_string() ? fb::parse_level(n->as_string()->get()) : std::nullopt;
  if (!l)
    bad(file, *n, ctx + "log_level", "debug, info, warn, error or fatal");
  return std::string(fb::level_name(*l));
}

// required = true / optional = true: what its end or its failure at start does to the launch.
void get_flags(const std::string &file, const toml::table &t, const std::string &ctx, Spec &s) {
  for (auto [key, flag] : {std::pair{"required", &s.required}, {"optional", &s.optional}})
    if (auto *b = t.get(key)) {
      if (!b->is_boolean())
        bad(file, *b, ctx + key, "true or false");
      *flag = b->as_boolean()->get();
    }
  if (s.required && s.optional)
    bad(file, *t.get("optional"), ctx + "optional",
        "not both required and optional (a required entry's failure ends the launch)");
  s.log_level = get_log_level(file, t, ctx);
}

// params = { name = value }: numbers and booleans, each key's line kept for later errors.
void get_params(const std::string &file, const toml::table &t, const std::string &ctx, Spec &s) {
  if (auto *p = t.get("params")) {
    if (!p->is_table())
      bad(file, *p, ctx + "params", "an inline table { name = value }");
    for (auto &[k, v] : *p->as_table()) {
      std::string key = ctx + "params." + std::string(k.str());
      s.param_lines.push_back(int(v.source().begin.line));
      if (v.is_boolean())
        s.params.emplace_back(std::string(k.str()), fb::Value{v.as_boolean()->get()});
      else if (v.is_integer())
        s.params.emplace_back(std::string(k.str()), fb::Value{std::int64_t(v.as_integer()->get())});
      else if (v.is_floating_point() && !std::isfinite(v.as_floating_point()->get()))
        bad(file, v, key, "a finite number (nan and inf are no parameter value)");
      else if (v.is_floating_point())
        s.params.emplace_back(std::string(k.str()), fb::Value{v.as_floating_point()->get()});
      else
        bad(file, v, key, "a number or a boolean");
    }
  }
}

Config parse_or_throw(std::string_view text, const std::string &file, const Places &places) {
  toml::table root;
  try {
    root = toml::parse(text, file);
  } catch (const toml::parse_error &e) {
    throw BadFile{file + ":" + std::to_string(e.source().begin.line) + ": " +
                  std::string(e.description())};
  }
  Config c;
  c.dir = std::filesystem::absolute(file).lexically_normal().parent_path().string();
  only_keys(file, root, "",
            {"blackboard", "component", "process", "activate", "remap", "log_level"});
  c.log_level = get_log_level(file, root, "");
  std::vector<std::pair<std::string, std::string>> file_remap;
  if (auto *r = root.get("remap"))
    file_remap = get_remap(file, *r, "remap");
  if (auto *bbn = root.get("blackboard"))
    parse_blackboard(file, *bbn, c);
  for (const char *kind : {"component", "process"}) {
    auto *arr = root.get(kind);
    if (!arr)
      continue;
    if (!arr->is_array_of_tables())
      bad(file, *arr, kind, std::string("[[") + kind + "]] tables");
    int idx = 0;
    for (auto &e : *arr->as_array()) {
      auto &t = *e.as_table();
      std::string ctx = std::string(kind) + "[" + std::to_string(idx++) + "].";
      bool comp = std::string(kind) == "component";
      if (comp)
        only_keys(file, t, ctx,
                  {"name", "binary", "args", "remap", "freq", "params", "restart", "max_restarts",
                   "restart_window", "cpus", "priority", "required", "optional", "log_level"});
      else
        only_keys(file, t, ctx,
                  {"name", "binary", "args", "restart", "max_restarts", "restart_window", "cpus",
                   "priority", "required", "optional", "log_level"});
      Spec s;
      s.component = comp;
      s.line = int(e.source().begin.line);
      s.ctx = ctx;
      s.name = get_string(file, t, "name", ctx, true);
      if (!plain_name(s.name, comp ? 31 : 64))
        bad(file, *t.get("name"), ctx + "name",
            std::string("1-") + (comp ? "31" : "64") + " chars of [A-Za-z0-9_.-] ('" + s.name +
                "' is not)");
      s.binary = get_string(file, t, "binary", ctx, true);
      s.args = get_strings(file, t, "args", ctx);
      locate(file, t, ctx, places, c, s);
      if (comp) {
        s.remap = file_remap;
        if (auto *r = t.get("remap"))
          for (auto &rule : get_remap(file, *r, ctx + "remap")) {
            std::erase_if(s.remap, [&](auto &e) { return e.first == rule.first; }); // its own wins
            s.remap.push_back(rule);
          }
      }
      s.restart = get_string(file, t, "restart", ctx, false, "never");
      if (s.restart != "never" && s.restart != "on-crash" && s.restart != "always")
        bad(file, *t.get("restart"), ctx + "restart", "\"never\", \"on-crash\" or \"always\"");
      if (auto *m = t.get("max_restarts")) {
        if (!m->is_integer() || m->as_integer()->get() < 1 || m->as_integer()->get() > 1000)
          bad(file, *m, ctx + "max_restarts", "an integer in [1, 1000]");
        s.max_restarts = int(m->as_integer()->get());
      }
      if (auto *w = t.get("restart_window")) {
        double v = w->value<double>().value_or(0);
        if (!w->is_number() || !(v > 0 && std::isfinite(v)))
          bad(file, *w, ctx + "restart_window", "a finite number of seconds > 0");
        s.restart_window_s = w->value<double>().value();
      }
      placement(file, t, ctx, s);
      get_flags(file, t, ctx, s);
      if (auto *f = t.get("freq")) {
        double v = f->value<double>().value_or(0);
        if (!f->is_number() || !(v > 0 && v <= 1000)) // written so that NaN fails too
          bad(file, *f, ctx + "freq", "a number of Hz in (0, 1000]");
        s.freq = f->value<double>().value();
      }
      get_params(file, t, ctx, s);
      for (auto &o : c.procs)
        if (o.name == s.name)
          bad(file, e, ctx + "name", "a name not used twice ('" + s.name + "' is)");
      c.procs.push_back(std::move(s));
    }
  }
  c.roots = get_strings(file, root, "activate", "");
  for (auto &r : c.roots) {
    bool found = false;
    for (auto &p : c.procs)
      found |= p.component && p.name == r;
    if (!found)
      bad(file, *root.get("activate"), "activate",
          "names of [[component]] entries ('" + r + "' is none)");
  }
  return c;
}

} // namespace

Places default_places(const std::string &bin_dir, const std::string &run) {
  Places p;
  std::error_code ec;
  auto share = std::filesystem::path(bin_dir) / FB_SHARE_FROM_BIN;
  auto canon = std::filesystem::weakly_canonical(share, ec);
  p.share = (ec ? share.lexically_normal() : canon).string();
  if (const char *e = std::getenv("FB_RUN_DIR"); e && *e) {
    p.run_dir = e;
    return p;
  }
  std::string state;
  if (const char *x = std::getenv("XDG_STATE_HOME"); x && *x == '/')
    state = x;
  else if (const char *h = std::getenv("HOME"); h && *h == '/')
    state = std::string(h) + "/.local/state";
  else
    state = "/tmp";
  p.run_dir = state + "/followball/runs/" + run;
  return p;
}

Result<Config> parse_launch(std::string_view text, const std::string &file, Places places) {
  // The defaults cost a readlink and the environment: only for a file that substitutes at all
  // (every parse of the fuzzer, and most launch files, does not).
  if ((places.share.empty() || places.run_dir.empty()) && text.find("${") != text.npos) {
    Places d = default_places(fb::self_dir(), std::filesystem::path(file).stem().string());
    if (places.share.empty())
      places.share = d.share;
    if (places.run_dir.empty())
      places.run_dir = d.run_dir;
  }
  try {
    return parse_or_throw(text, file, places);
  } catch (const BadFile &b) { // the parse unwinds to here, and no further
    return Error{Errc::invalid_argument, b.msg};
  }
}

Result<Config> load_launch(const std::string &file, Places places) {
  struct stat sb {};
  if (stat(file.c_str(), &sb) != 0 || !S_ISREG(sb.st_mode))
    return Error{Errc::invalid_argument,
                 file + ": cannot read it (" +
                     (access(file.c_str(), F_OK) ? "no such file" : "not a regular file") + ")"};
  std::ifstream f(file);
  std::stringstream ss;
  ss << f.rdbuf();
  if (!f)
    return Error{Errc::invalid_argument, file + ": cannot read it"};
  return parse_launch(ss.str(), file, std::move(places));
}

std::vector<std::string> shared_launch_files(const std::string &share) {
  std::vector<std::string> names;
  std::error_code ec;
  for (auto &e : std::filesystem::directory_iterator(share + "/launch", ec))
    if (e.path().extension() == ".toml" && e.is_regular_file(ec))
      names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

Result<std::string> find_launch(const std::string &arg, const std::string &share) {
  if (access(arg.c_str(), F_OK) == 0 || arg.find('/') != std::string::npos)
    return arg; // a path: load_launch says what is wrong with it
  for (const std::string &c : {share + "/launch/" + arg, share + "/launch/" + arg + ".toml"}) {
    struct stat sb {};
    if (stat(c.c_str(), &sb) == 0 && S_ISREG(sb.st_mode))
      return c;
  }
  std::string hint =
      did_you_mean(std::filesystem::path(arg).stem().string(), shared_launch_files(share));
  return Error{Errc::invalid_argument,
               arg + ": no such file, nor a launch file of that name in " + share + "/launch" +
                   (hint.empty() ? " (fb-launch --list names them)" : hint)};
}

} // namespace fb::launch
