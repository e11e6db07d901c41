// fb-launch: starts a whole system from one TOML file — fbd, the component processes, plain
// processes (a simulator) — activates the roots, restarts what its policy says, and stops
// everything cleanly on SIGINT/SIGTERM (roots deactivated first, so actuators are left stopped).
//
//   fb-launch FILE [--name NAME] [--duration S]
//
//   [blackboard]                 # all keys optional
//   name = "followball"          # --name wins
//   capacity = 1024
//   pools = ["4K:64", "1M:16"]
//   clock = "wall"               # or "external" (a simulator drives it)
//   [[component]]
//   name = "Head"                # registered name
//   binary = "fb-head"           # next to fb-launch, or a path
//   args = []
//   freq = 10                    # Hz, else the contract's default
//   params = { kp = 2.0 }
//   restart = "never"            # never | on-crash | always
//   [[process]]                  # not a component: started after the components
//   name = "sim"
//   binary = "fb-sim"
//   args = ["--realtime"]
//   activate = ["FollowBall"]    # top level: roots, activated as operator "fb-launch"
//
// A malformed file gets an error naming the line and the key, and nothing is started.
#include <CLI/CLI.hpp>
#include <toml++/toml.h>

#include <cerrno>
#include <cstdarg>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <map>
#include <optional>
#include <spawn.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

#include "fb/activation.hpp"
#include "fb/blackboard.hpp"

extern char **environ;
using namespace std::chrono_literals;

namespace {

struct Spec {
  std::string name, binary;
  std::vector<std::string> args;
  double freq = 0;
  std::vector<std::pair<std::string, fb::Value>> params;
  std::string restart = "never";
  bool component = true;
  pid_t pid = -1;
  int restarts = 0;
};

struct Config {
  std::string name;
  std::optional<std::int64_t> capacity;
  std::vector<std::string> pools;
  std::string clock = "wall";
  std::vector<Spec> procs;
  std::vector<std::string> roots;
};

struct BadFile {
  std::string msg;
};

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
    for (auto *a : allowed) ok |= k.str() == a;
    if (!ok) {
      std::string list;
      for (auto *a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      throw BadFile{where(file, v) + ": unknown key '" + ctx + std::string(k.str()) +
                    "' (expected one of: " + list + ")"};
    }
  }
}

std::string get_string(const std::string &file, const toml::table &t, const char *k,
                       const std::string &ctx, bool required, std::string def = {}) {
  const toml::node *n = t.get(k);
  if (!n) {
    if (required) throw BadFile{where(file, t) + ": missing key '" + ctx + k + "' (a string)"};
    return def;
  }
  if (!n->is_string() || n->as_string()->get().empty()) bad(file, *n, ctx + k, "a non-empty string");
  return n->as_string()->get();
}

std::vector<std::string> get_strings(const std::string &file, const toml::table &t, const char *k,
                                     const std::string &ctx) {
  std::vector<std::string> out;
  const toml::node *n = t.get(k);
  if (!n) return out;
  if (!n->is_array()) bad(file, *n, ctx + k, "an array of strings");
  for (auto &e : *n->as_array()) {
    if (!e.is_string()) bad(file, e, ctx + k, "an array of strings");
    out.push_back(e.as_string()->get());
  }
  return out;
}

Config parse(const std::string &file) {
  toml::table root;
  try {
    root = toml::parse_file(file);
  } catch (const toml::parse_error &e) {
    throw BadFile{file + ":" + std::to_string(e.source().begin.line) + ": " +
                  std::string(e.description())};
  }
  Config c;
  only_keys(file, root, "", {"blackboard", "component", "process", "activate"});
  if (auto *bbn = root.get("blackboard")) {
    if (!bbn->is_table()) bad(file, *bbn, "blackboard", "a table");
    auto &t = *bbn->as_table();
    only_keys(file, t, "blackboard.", {"name", "capacity", "pools", "clock"});
    c.name = get_string(file, t, "name", "blackboard.", false);
    if (auto *cap = t.get("capacity")) {
      if (!cap->is_integer() || cap->as_integer()->get() < 1)
        bad(file, *cap, "blackboard.capacity", "an integer >= 1");
      c.capacity = cap->as_integer()->get();
    }
    c.pools = get_strings(file, t, "pools", "blackboard.");
    c.clock = get_string(file, t, "clock", "blackboard.", false, "wall");
    if (c.clock != "wall" && c.clock != "external")
      bad(file, *t.get("clock"), "blackboard.clock", "\"wall\" or \"external\"");
  }
  for (const char *kind : {"component", "process"}) {
    auto *arr = root.get(kind);
    if (!arr) continue;
    if (!arr->is_array_of_tables()) bad(file, *arr, kind, std::string("[[") + kind + "]] tables");
    int idx = 0;
    for (auto &e : *arr->as_array()) {
      auto &t = *e.as_table();
      std::string ctx = std::string(kind) + "[" + std::to_string(idx++) + "].";
      bool comp = std::string(kind) == "component";
      if (comp) only_keys(file, t, ctx, {"name", "binary", "args", "freq", "params", "restart"});
      else only_keys(file, t, ctx, {"name", "binary", "args", "restart"});
      Spec s;
      s.component = comp;
      s.name = get_string(file, t, "name", ctx, true);
      s.binary = get_string(file, t, "binary", ctx, true);
      s.args = get_strings(file, t, "args", ctx);
      s.restart = get_string(file, t, "restart", ctx, false, "never");
      if (s.restart != "never" && s.restart != "on-crash" && s.restart != "always")
        bad(file, *t.get("restart"), ctx + "restart", "\"never\", \"on-crash\" or \"always\"");
      if (auto *f = t.get("freq")) {
        if (!(f->is_number()) || f->value<double>().value_or(0) <= 0 || f->value<double>().value_or(0) > 1000)
          bad(file, *f, ctx + "freq", "a number of Hz in (0, 1000]");
        s.freq = f->value<double>().value();
      }
      if (auto *p = t.get("params")) {
        if (!p->is_table()) bad(file, *p, ctx + "params", "an inline table { name = value }");
        for (auto &[k, v] : *p->as_table()) {
          std::string key = ctx + "params." + std::string(k.str());
          if (v.is_boolean()) s.params.emplace_back(std::string(k.str()), fb::Value{v.as_boolean()->get()});
          else if (v.is_integer()) s.params.emplace_back(std::string(k.str()), fb::Value{std::int64_t(v.as_integer()->get())});
          else if (v.is_floating_point()) s.params.emplace_back(std::string(k.str()), fb::Value{v.as_floating_point()->get()});
          else bad(file, v, key, "a number or a boolean");
        }
      }
      for (auto &o : c.procs)
        if (o.name == s.name) bad(file, e, ctx + "name", "a name not used twice ('" + s.name + "' is)");
      c.procs.push_back(std::move(s));
    }
  }
  c.roots = get_strings(file, root, "activate", "");
  for (auto &r : c.roots) {
    bool found = false;
    for (auto &p : c.procs) found |= p.component && p.name == r;
    if (!found) bad(file, *root.get("activate"), "activate", "names of [[component]] entries ('" + r + "' is none)");
  }
  return c;
}

std::string g_bin_dir;

std::string resolve(const std::string &b) {
  if (b.find('/') != std::string::npos) return b;
  return g_bin_dir + "/" + b;
}

pid_t start(const std::string &bin, const std::vector<std::string> &args) {
  std::vector<std::string> argv{bin};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char *> a;
  for (auto &s : argv) a.push_back(s.data());
  a.push_back(nullptr);
  pid_t pid = -1;
  posix_spawnattr_t at;
  posix_spawnattr_init(&at);
  sigset_t none;
  sigemptyset(&none);
  posix_spawnattr_setsigmask(&at, &none); // children get the signals we block for sigwait
  posix_spawnattr_setflags(&at, POSIX_SPAWN_SETSIGMASK);
  int r = posix_spawn(&pid, a[0], nullptr, &at, a.data(), environ);
  posix_spawnattr_destroy(&at);
  return r == 0 ? pid : -1;
}

void log(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
void log(const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  std::fprintf(stderr, "fb-launch: ");
  std::vfprintf(stderr, fmt, ap);
  std::fprintf(stderr, "\n");
  va_end(ap);
}

bool wait_registered(fb::Blackboard &bb, const Spec &s, std::chrono::milliseconds limit) {
  auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    auto c = fb::component(bb, s.name);
    if (c && c->pid == s.pid && c->state == fb::ComponentState::inactive) return true;
    int st;
    if (waitpid(s.pid, &st, WNOHANG) == s.pid) return false;
    std::this_thread::sleep_for(2ms); // start-up only; not a synchronisation of the system
  }
  return false;
}

} // namespace

int main(int argc, char **argv) {
  CLI::App app{"fb-launch: start fbd and a system of components from a TOML file"};
  std::string file, name;
  double duration = 0;
  app.add_option("FILE", file, "launch file (TOML)")->required();
  app.add_option("-n,--name", name, "blackboard name (overrides the file's)");
  app.add_option("--duration", duration, "stop by itself after S seconds (0: run until signalled)");
  CLI11_PARSE(app, argc, argv);
  {
    char buf[4096];
    ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
    buf[n > 0 ? n : 0] = 0;
    g_bin_dir = std::string(buf).substr(0, std::string(buf).rfind('/'));
  }
  Config cfg;
  try {
    cfg = parse(file);
  } catch (const BadFile &e) {
    std::fprintf(stderr, "fb-launch: %s\n", e.msg.c_str());
    return 1;
  }
  if (!name.empty()) cfg.name = name;
  if (cfg.name.empty()) cfg.name = fb::Blackboard::default_name();
  for (auto &p : cfg.procs)
    if (access(resolve(p.binary).c_str(), X_OK) != 0) {
      std::fprintf(stderr, "fb-launch: %s: binary '%s' of '%s' not found or not executable\n",
                   file.c_str(), resolve(p.binary).c_str(), p.name.c_str());
      return 1;
    }
  sigset_t mask;
  sigemptyset(&mask);
  sigaddset(&mask, SIGINT);
  sigaddset(&mask, SIGTERM);
  sigaddset(&mask, SIGCHLD);
  sigprocmask(SIG_BLOCK, &mask, nullptr);

  std::vector<std::string> fargs{"--name", cfg.name, "--clock", cfg.clock};
  if (cfg.capacity) fargs.insert(fargs.end(), {"--capacity", std::to_string(*cfg.capacity)});
  for (auto &p : cfg.pools) fargs.insert(fargs.end(), {"--pool", p});
  pid_t fbd = start(g_bin_dir + "/fbd", fargs);
  std::optional<fb::Blackboard> bb;
  for (int i = 0; i < 5000 && !bb; ++i) {
    if (auto r = fb::Blackboard::attach(cfg.name, "fb-launch")) bb.emplace(std::move(*r));
    else {
      int st;
      if (waitpid(fbd, &st, WNOHANG) == fbd) {
        log("fbd did not start (exit %d)", WIFEXITED(st) ? WEXITSTATUS(st) : -1);
        return 1;
      }
      std::this_thread::sleep_for(2ms);
    }
  }
  if (!bb) {
    log("fbd did not come up on '%s'", cfg.name.c_str());
    kill(fbd, SIGTERM);
    return 1;
  }
  int rc = 0;
  auto spawn_one = [&](Spec &s) {
    std::vector<std::string> args{"--blackboard", cfg.name};
    if (s.component) args.insert(args.end(), {"--name", s.name});
    args.insert(args.end(), s.args.begin(), s.args.end());
    s.pid = start(resolve(s.binary), args);
    if (s.pid < 0) return false;
    if (!s.component) return true;
    if (!wait_registered(*bb, s, 10s)) {
      log("component '%s' did not register", s.name.c_str());
      return false;
    }
    if (s.freq > 0 || !s.params.empty()) {
      if (auto st = fb::modulate(*bb, s.name, {s.freq, s.params}); !st) {
        log("%s: %s", file.c_str(), st.message().c_str());
        return false;
      }
    }
    return true;
  };
  auto shutdown = [&] {
    for (auto it = cfg.roots.rbegin(); it != cfg.roots.rend(); ++it)
      (void)fb::deactivate(*bb, *it, "fb-launch", true);
    // Give on_deactivate a moment to leave actuators stopped, then end the processes.
    for (auto &s : cfg.procs)
      if (s.component && s.pid > 0) {
        auto deadline = std::chrono::steady_clock::now() + 2s;
        while (std::chrono::steady_clock::now() < deadline) {
          auto c = fb::component(*bb, s.name);
          if (!c || c->state != fb::ComponentState::deactivating) break;
          std::this_thread::sleep_for(2ms);
        }
      }
    for (auto it = cfg.procs.rbegin(); it != cfg.procs.rend(); ++it)
      if (it->pid > 0) kill(it->pid, SIGTERM);
    for (auto &s : cfg.procs) {
      if (s.pid <= 0) continue;
      auto deadline = std::chrono::steady_clock::now() + 5s;
      int st;
      while (waitpid(s.pid, &st, WNOHANG) == 0) {
        if (std::chrono::steady_clock::now() > deadline) {
          kill(s.pid, SIGKILL);
          waitpid(s.pid, &st, 0);
          break;
        }
        std::this_thread::sleep_for(2ms);
      }
    }
    bb.reset();
    kill(fbd, SIGTERM);
    waitpid(fbd, nullptr, 0);
  };
  for (auto &s : cfg.procs)
    if (s.component && !spawn_one(s)) {
      shutdown();
      return 1;
    }
  for (auto &s : cfg.procs)
    if (!s.component && !spawn_one(s)) {
      log("cannot start '%s'", s.name.c_str());
      shutdown();
      return 1;
    }
  for (auto &r : cfg.roots)
    if (auto st = fb::activate(*bb, r, "fb-launch", true); !st) {
      log("activate %s: %s", r.c_str(), st.message().c_str());
      rc = 3;
    }
  log("running on blackboard '%s': %zu processes, roots:%s", cfg.name.c_str(), cfg.procs.size(),
      [&] {
        std::string s;
        for (auto &r : cfg.roots) s += " " + r;
        return s;
      }().c_str());
  auto t_end = std::chrono::steady_clock::now() +
               std::chrono::milliseconds(std::int64_t(duration * 1000));
  for (;;) {
    timespec to{0, 200'000'000};
    if (duration > 0) {
      auto left = t_end - std::chrono::steady_clock::now();
      if (left <= 0s) break;
      auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(left).count();
      if (ns < 200'000'000) to.tv_nsec = long(ns);
    }
    siginfo_t si;
    int sig = sigtimedwait(&mask, &si, duration > 0 ? &to : nullptr);
    if (sig == SIGINT || sig == SIGTERM) {
      log("signal %s: stopping", strsignal(sig));
      break;
    }
    if (sig != SIGCHLD) continue;
    int st;
    pid_t p;
    bool fbd_gone = false;
    while ((p = waitpid(-1, &st, WNOHANG)) > 0) {
      if (p == fbd) {
        fbd_gone = true;
        continue;
      }
      for (auto &s : cfg.procs) {
        if (s.pid != p) continue;
        bool crashed = WIFSIGNALED(st) || (WIFEXITED(st) && WEXITSTATUS(st) != 0);
        log("'%s' (pid %d) %s", s.name.c_str(), p,
            crashed ? (WIFSIGNALED(st) ? strsignal(WTERMSIG(st)) : "failed") : "exited");
        s.pid = -1;
        if (s.restart == "always" || (s.restart == "on-crash" && crashed)) {
          std::vector<fb::Holder> restore;
          if (s.component) {
            // fbd marks the crash and keeps who held it: wait for that, then restore it.
            for (int i = 0; i < 2500; ++i) {
              auto c = fb::component(*bb, s.name);
              if (c && (c->state == fb::ComponentState::crashed ||
                        c->state == fb::ComponentState::not_running)) {
                restore = c->previous;
                break;
              }
              std::this_thread::sleep_for(2ms);
            }
          }
          ++s.restarts;
          if (!spawn_one(s)) {
            log("restart of '%s' failed", s.name.c_str());
            continue;
          }
          for (auto &h : restore) {
            auto r = fb::activate(*bb, s.name, h.name, !h.component);
            log("restarted '%s', re-activated for %s: %s", s.name.c_str(), h.name.c_str(),
                r.ok() ? "ok" : r.message().c_str());
          }
        }
      }
    }
    if (fbd_gone) {
      log("fbd exited: stopping");
      rc = 1;
      break;
    }
  }
  shutdown();
  return rc;
}
