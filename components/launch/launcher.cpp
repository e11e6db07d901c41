#include "launcher.hpp"
#include "reaper.hpp"

#include <cerrno>
#include <csignal>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <poll.h>
#include <sched.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

#include "fb/activation.hpp"
#include "fb/blackboard.hpp"
#include "fb/logging.hpp"
#include "fb/os.hpp"
#include "launch_file.hpp"

extern char **environ;
using namespace std::chrono_literals;

namespace fb::launch {

namespace {

std::string g_bin_dir;

std::string resolve(const std::string &b) {
  if (b.find('/') != std::string::npos)
    return b;
  return g_bin_dir + "/" + b;
}

// The child dies with us (deathsig) and, with own_group, leads a process group of its own, which
// stop() and the Reaper signal as a whole.
pid_t start(const std::string &bin, const std::vector<std::string> &args, int deathsig,
            bool own_group = false, std::vector<std::string> env = {}) {
  std::vector<std::string> argv{bin};
  argv.insert(argv.end(), args.begin(), args.end());
  return fb::spawn(argv, {.death_signal = deathsig, .own_group = own_group, .env = std::move(env)});
}

void log(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
void log(const char *fmt, ...) {
  char buf[1024];
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  fb::log::write(fb::LogLevel::info, buf);
}

// What `BINARY --contract --name NAME` prints (every fb::run_component binary can), or "" if it
// prints nothing within 5 s. Spawned with a pipe: the path comes from the file, no shell.
std::string contract_of(const std::string &bin, const std::string &name) {
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0)
    return {};
  pid_t pid = fb::spawn({bin, "--contract", "--name", name},
                        {.stdout_fd = fds[1], .stderr_to = "/dev/null"});
  close(fds[1]);
  std::string out;
  auto end = std::chrono::steady_clock::now() + 5s;
  for (char buf[4096];;) {
    pollfd pfd{fds[0], POLLIN, 0};
    if (poll(&pfd, 1, 100) > 0) {
      ssize_t n = read(fds[0], buf, sizeof buf);
      if (n <= 0)
        break;
      out.append(buf, std::size_t(n));
    }
    if (std::chrono::steady_clock::now() > end) {
      out.clear();
      break;
    }
  }
  close(fds[0]);
  if (pid > 0) {
    kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
  }
  return out;
}

// A component's params against its own contract before anything starts: unknown names, wrong
// types and out-of-range values are FILE:LINE errors here, not failures after fbd is up.
bool params_fit_contract(const Spec &s, const std::string &bin, const std::string &file) {
  if (!s.component || s.params.empty())
    return true;
  auto c = nlohmann::json::parse(contract_of(bin, s.name), nullptr, false);
  if (!c.is_object() || !c.contains("params") || !c["params"].is_array())
    return true; // cannot tell
  for (std::size_t i = 0; i < s.params.size(); ++i) {
    auto &[k, v] = s.params[i];
    std::string where =
        file + ":" + std::to_string(s.param_lines[i]) + ": key '" + s.ctx + "params." + k + "': ";
    const nlohmann::json *spec = nullptr;
    std::string known;
    for (auto &p : c["params"]) {
      known += (known.empty() ? "" : ", ") + p.value("name", "");
      if (p.value("name", "") == k)
        spec = &p;
    }
    if (!spec) {
      std::fprintf(stderr, "fb-launch: %scomponent '%s' has no parameter '%s' (it has: %s)\n",
                   where.c_str(), s.name.c_str(), k.c_str(), known.c_str());
      return false;
    }
    std::string type = spec->value("type", "double");
    bool is_bool = std::holds_alternative<bool>(v),
         is_int = std::holds_alternative<std::int64_t>(v);
    double x = is_bool  ? double(std::get<bool>(v))
               : is_int ? double(std::get<std::int64_t>(v))
                        : std::get<double>(v);
    bool type_ok = type == "bool" ? is_bool : type == "int" ? is_int : !is_bool;
    if (!type_ok) {
      std::fprintf(stderr, "fb-launch: %sexpected %s %s\n", where.c_str(),
                   type == "int" ? "an" : "a", type.c_str());
      return false;
    }
    double lo = spec->value("min", 0.0), hi = spec->value("max", 0.0);
    if ((lo != 0 || hi != 0) && !(x >= lo && x <= hi)) {
      std::fprintf(stderr, "fb-launch: %s%s is out of range [%s, %s]\n", where.c_str(),
                   fb::to_string(v).c_str(), fb::to_string(fb::Value{lo}).c_str(),
                   fb::to_string(fb::Value{hi}).c_str());
      return false;
    }
  }
  return true;
}

bool wait_registered(fb::Blackboard &bb, const Spec &s, std::chrono::milliseconds limit) {
  auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    auto c = fb::component(bb, s.name);
    if (c && c->pid == s.pid && c->state == fb::ComponentState::inactive)
      return true;
    int st;
    if (waitpid(s.pid, &st, WNOHANG) == s.pid)
      return false;
    std::this_thread::sleep_for(2ms); // start-up only; not a synchronisation of the system
  }
  return false;
}

// The supervisor: fbd (unless attached), the processes, the roots, restarts, the shutdown.
class Launcher {
public:
  Launcher(Config cfg, std::string file, bool attach)
      : cfg_(std::move(cfg)), file_(std::move(file)), attach_(attach) {}

  int run(double duration) {
    if (int rc = bring_up_blackboard())
      return rc;
    for (auto &s : cfg_.procs)
      if (s.component && !spawn_one(s))
        return stop(1);
    // The roots go active before the plain processes start: a simulator driving the clock in
    // lockstep then finds them ticking at its first step, so a run never depends on how many
    // ticks it managed before the activation (the race that made lockstep runs differ).
    int rc = 0;
    for (auto &r : cfg_.roots) {
      if (auto st = fb::activate(*bb_, r, "fb-launch", true); !st) {
        log("activate %s: %s", r.c_str(), st.message().c_str());
        rc = 3;
      } else {
        activated_.push_back(r);
      }
    }
    for (auto &s : cfg_.procs)
      if (!s.component && !spawn_one(s)) {
        log("cannot start '%s'", s.name.c_str());
        return stop(1);
      }
    std::string roots;
    for (auto &r : cfg_.roots)
      roots += " " + r;
    log("running on blackboard '%s'%s: %zu processes, roots:%s", cfg_.name.c_str(),
        attach_ ? " (attached)" : "", cfg_.procs.size(), roots.c_str());
    int loop_rc = supervise(duration);
    return stop(loop_rc ? loop_rc : rc);
  }

private:
  // Refuses a name a live fbd serves (unless --attach), and makes sure the blackboard it then
  // uses is its own fbd's, not one that another fbd raced it to.
  int bring_up_blackboard() {
    auto live = fb::Blackboard::attach(cfg_.name, "fb-launch");
    if (live && !attach_) {
      log("blackboard '%s' is already served by a live fbd (pid %d); refusing to start on it "
          "(--attach starts the components there and leaves the rest alone)",
          cfg_.name.c_str(), live->daemon_info().pid);
      return 3;
    }
    if (attach_) {
      if (!live) {
        log("--attach: %s", live.message().c_str());
        return 4;
      }
      bb_.emplace(std::move(*live));
      fb::log::attach(*bb_);
      return 0;
    }
    std::vector<std::string> fargs{"--name", cfg_.name, "--clock", cfg_.clock};
    if (cfg_.capacity)
      fargs.insert(fargs.end(), {"--capacity", std::to_string(*cfg_.capacity)});
    for (auto &p : cfg_.pools)
      fargs.insert(fargs.end(), {"--pool", p});
    // SIGTERM: it removes the segment. A group of its own, as every child's: the terminal's
    // Ctrl-C reaches fb-launch alone, which deactivates the roots (stopping the walk) before it
    // ends fbd; fbd seeing the Ctrl-C too would go first and leave the actuators unstopped.
    fbd_ = start(g_bin_dir + "/fbd", fargs, SIGTERM, true, {"FB_LOG_LEVEL=" + level_for({})});
    for (int i = 0; i < 5000 && !bb_; ++i) {
      if (auto r = fb::Blackboard::attach(cfg_.name, "fb-launch")) {
        if (r->daemon_info().pid != fbd_) {
          log("another fbd (pid %d) took blackboard '%s' first; refusing", r->daemon_info().pid,
              cfg_.name.c_str());
          return 3;
        }
        bb_.emplace(std::move(*r));
        fb::log::attach(*bb_);
      } else {
        int st;
        if (waitpid(fbd_, &st, WNOHANG) == fbd_) {
          log("fbd did not start (exit %d)", WIFEXITED(st) ? WEXITSTATUS(st) : -1);
          fbd_ = -1;
          return 1;
        }
        std::this_thread::sleep_for(2ms); // start-up only; not a synchronisation of the system
      }
    }
    if (!bb_) {
      log("fbd did not come up on '%s'", cfg_.name.c_str());
      return 1;
    }
    return 0;
  }

  // The launch file's cpus and priority, set by us on the started process: where the user lacks
  // the right (CAP_SYS_NICE, an rtprio limit) it runs as usual, after one line saying so.
  static void place(const Spec &s) {
    if (!s.cpus.empty()) {
      cpu_set_t set;
      CPU_ZERO(&set);
      for (int c : s.cpus)
        CPU_SET(c, &set);
      if (sched_setaffinity(s.pid, sizeof set, &set) != 0)
        log("'%s': cpus not applied (%s): it runs on any CPU", s.name.c_str(), strerror(errno));
    }
    if (s.priority > 0) {
      sched_param sp{};
      sp.sched_priority = s.priority;
      if (sched_setscheduler(s.pid, SCHED_FIFO, &sp) != 0)
        log("'%s': SCHED_FIFO priority %d not applied (%s: needs CAP_SYS_NICE or an rtprio "
            "limit): it runs at normal priority",
            s.name.c_str(), s.priority, strerror(errno));
    }
  }

  // An entry's log level: its own, the file's, else ours (--log-level, $FB_LOG_LEVEL).
  std::string level_for(const Spec &s) const {
    return !s.log_level.empty()      ? s.log_level
           : !cfg_.log_level.empty() ? cfg_.log_level
                                     : std::string(fb::level_name(fb::log::level()));
  }

  bool spawn_one(Spec &s) {
    std::vector<std::string> args{"--blackboard", cfg_.name};
    if (s.component)
      args.insert(args.end(), {"--name", s.name});
    for (auto &[from, to] : s.remap)
      args.insert(args.end(), {"--remap", from + "=" + to});
    args.insert(args.end(), s.args.begin(), s.args.end());
    s.pid = start(resolve(s.binary), args, SIGKILL, true, {"FB_LOG_LEVEL=" + level_for(s)});
    s.started_at = mono_ns();
    if (s.pid < 0)
      return false;
    reaper_.watch(s.pid);
    place(s);
    if (!s.component)
      return true;
    if (!wait_registered(*bb_, s, 10s)) {
      log("component '%s' did not register", s.name.c_str());
      return false;
    }
    if (s.freq > 0 || !s.params.empty()) {
      if (auto st = fb::modulate(*bb_, s.name, {s.freq, s.params}); !st) {
        log("%s: %s", file_.c_str(), st.message().c_str());
        return false;
      }
    }
    return true;
  }

  // Until a signal, the duration, fbd's end or a root giving up. Returns the exit status.
  int supervise(double duration) {
    sigset_t mask;
    sigemptyset(&mask);
    for (int sg : {SIGINT, SIGTERM, SIGCHLD})
      sigaddset(&mask, sg);
    const std::int64_t t_end = mono_ns() + std::int64_t(duration * 1e9);
    for (;;) {
      std::int64_t now = mono_ns(), wake = now + 200'000'000; // fbd's liveness, when attached
      if (duration > 0)
        wake = std::min(wake, t_end);
      for (auto &s : cfg_.procs)
        if (s.restart_at)
          wake = std::min(wake, s.restart_at);
      if (duration > 0 && now >= t_end)
        return 0;
      std::int64_t left = std::max<std::int64_t>(0, wake - now);
      timespec to{time_t(left / 1'000'000'000), long(left % 1'000'000'000)};
      siginfo_t si;
      int sig = sigtimedwait(&mask, &si, &to);
      if (sig == SIGINT || sig == SIGTERM) {
        log("signal %s: stopping", strsignal(sig));
        return 0;
      }
      if (auto st = bb_->alive(); !st) {
        log("%s: stopping", st.message().c_str());
        return 4;
      }
      if (auto rc = reap()) // an exit status: the system stops
        return *rc;
      for (auto &s : cfg_.procs)
        if (s.restart_at && mono_ns() >= s.restart_at)
          restart(s);
    }
  }

  bool is_root(const std::string &n) const {
    for (auto &r : cfg_.roots)
      if (r == n)
        return true;
    return false;
  }

  std::optional<int> reap() {
    int st;
    pid_t p;
    while ((p = waitpid(-1, &st, WNOHANG)) > 0) {
      if (p == fbd_) {
        fbd_ = -1;
        log("fbd exited: stopping");
        return 4;
      }
      for (auto &s : cfg_.procs) {
        if (s.pid != p)
          continue;
        end_group(s.pid); // what it forked goes with it, also before a restart
        bool crashed = WIFSIGNALED(st) || (WIFEXITED(st) && WEXITSTATUS(st) != 0);
        // Its own failure (a bad argument, a missing file) before it ran 2 s: the system it
        // belongs to cannot run as written (a simulator that never starts freezes the clock).
        bool failed_at_start = WIFEXITED(st) && WEXITSTATUS(st) != 0 && s.restarts == 0 &&
                               mono_ns() - s.started_at < 2'000'000'000;
        log("'%s' (pid %d) %s", s.name.c_str(), p,
            crashed ? (WIFSIGNALED(st) ? strsignal(WTERMSIG(st)) : "failed") : "exited");
        s.pid = -1;
        bool again = s.restart == "always" || (s.restart == "on-crash" && crashed);
        if (again && schedule_restart(s))
          continue;
        if (again && is_root(s.name)) {
          log("root '%s' gave up: stopping", s.name.c_str());
          return 3;
        }
        if (s.required) {
          log("'%s' is required (its entry says so): stopping", s.name.c_str());
          return crashed ? 1 : 0;
        }
        if (failed_at_start && !again && !s.optional) {
          log("'%s' failed at start (exit %d; its output above says why): stopping (optional = "
              "true in its entry lets the launch go on without it)",
              s.name.c_str(), WEXITSTATUS(st));
          return 1;
        }
      }
    }
    return std::nullopt;
  }

  // Back-off 0.1 s doubling to 5 s (reset after 10 s of good running); at most max_restarts in
  // restart_window seconds, then it gives up (false).
  bool schedule_restart(Spec &s) {
    std::int64_t now = mono_ns();
    if (now - s.started_at > 10'000'000'000)
      s.backoff_s = 0.1;
    std::erase_if(s.recent,
                  [&](std::int64_t t) { return now - t > std::int64_t(s.restart_window_s * 1e9); });
    if (int(s.recent.size()) >= s.max_restarts) {
      log("giving up on '%s': %d restarts within %g s", s.name.c_str(), s.max_restarts,
          s.restart_window_s);
      s.gave_up = true;
      return false;
    }
    s.restore.clear();
    if (s.component) {
      // fbd marks the crash and keeps who held it: wait for that, then restore it on restart.
      for (int i = 0; i < 2500; ++i) {
        auto c = fb::component(*bb_, s.name);
        if (c && (c->state == fb::ComponentState::crashed ||
                  c->state == fb::ComponentState::not_running)) {
          s.restore = c->previous;
          break;
        }
        std::this_thread::sleep_for(2ms);
      }
    }
    s.restart_at = now + std::int64_t(s.backoff_s * 1e9);
    log("restarting '%s' in %.1f s", s.name.c_str(), s.backoff_s);
    s.backoff_s = std::min(5.0, s.backoff_s * 2);
    return true;
  }

  void restart(Spec &s) {
    s.restart_at = 0;
    s.recent.push_back(mono_ns());
    ++s.restarts;
    if (!spawn_one(s)) {
      log("restart of '%s' failed", s.name.c_str());
      if (s.pid > 0)
        return; // it runs but did not register: its exit comes through reap()
      schedule_restart(s);
      return;
    }
    for (auto &h : s.restore) {
      auto r = fb::activate(*bb_, s.name, h.name, !h.component);
      log("restarted '%s', re-activated for %s: %s", s.name.c_str(), h.name.c_str(),
          r.ok() ? "ok" : r.message().c_str());
    }
  }

  // Undoes exactly its own activations (the roots first, so actuators are left stopped), ends
  // its processes, and its fbd if it started one.
  int stop(int rc) {
    if (bb_ && bb_->alive()) {
      for (auto it = activated_.rbegin(); it != activated_.rend(); ++it)
        (void)fb::release_hold(*bb_, *it, "fb-launch"); // not held any more: fine
      for (auto &s : cfg_.procs)
        if (s.component && s.pid > 0) {
          auto deadline = std::chrono::steady_clock::now() + 2s;
          while (std::chrono::steady_clock::now() < deadline) {
            auto c = fb::component(*bb_, s.name);
            if (!c || c->state != fb::ComponentState::deactivating)
              break;
            std::this_thread::sleep_for(2ms);
          }
        }
    }
    for (auto it = cfg_.procs.rbegin(); it != cfg_.procs.rend(); ++it)
      if (it->pid > 0)
        signal_group(it->pid, SIGTERM); // the process and whatever it forked
    for (auto &s : cfg_.procs) {
      if (s.pid <= 0)
        continue;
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
      end_group(s.pid);
    }
    fb::log::detach();
    bb_.reset();
    if (fbd_ > 0) {
      kill(fbd_, SIGTERM);
      waitpid(fbd_, nullptr, 0);
    }
    return rc;
  }

  // A group whose leader is reaped: what is left of it is killed, and the guard forgets it.
  void end_group(pid_t pgid) {
    signal_group(pgid, SIGKILL);
    reaper_.forget(pgid);
  }

  Reaper reaper_; // first: forked before any thread exists
  Config cfg_;
  std::string file_;
  bool attach_;
  pid_t fbd_ = -1;
  std::optional<fb::Blackboard> bb_;
  std::vector<std::string> activated_;
};

} // namespace

int run_launch(const LaunchOptions &o) {
  g_bin_dir = o.bin_dir;
  Places places = default_places(
      o.bin_dir, o.name.empty() ? std::filesystem::path(o.file).stem().string() : o.name);
  if (!o.run_dir.empty())
    places.run_dir = std::filesystem::absolute(o.run_dir).lexically_normal().string();
  auto file = find_launch(o.file, places.share);
  auto loaded = file ? load_launch(*file, places) : Result<Config>(file.error());
  if (!loaded) {
    std::fprintf(stderr, "fb-launch: %s\n", loaded.message().c_str());
    return 1;
  }
  Config cfg = std::move(*loaded);
  if (cfg.uses_run_dir) {
    std::error_code ec;
    std::filesystem::create_directories(places.run_dir, ec);
    if (ec) {
      std::fprintf(stderr, "fb-launch: --run-dir %s: cannot create it (%s)\n",
                   places.run_dir.c_str(), ec.message().c_str());
      return 1;
    }
    log("outputs in %s", places.run_dir.c_str());
  }
  if (!o.name.empty())
    cfg.name = o.name;
  if (cfg.name.empty())
    cfg.name = fb::Blackboard::default_name();
  for (auto &p : cfg.procs) {
    struct stat sb {};
    std::string b = resolve(p.binary);
    if (stat(b.c_str(), &sb) != 0 || !S_ISREG(sb.st_mode) || access(b.c_str(), X_OK) != 0) {
      std::fprintf(stderr, "fb-launch: %s:%d: binary '%s' of '%s' not found or not executable\n",
                   file->c_str(), p.line, b.c_str(), p.name.c_str());
      return 1;
    }
    if (!params_fit_contract(p, b, *file))
      return 1;
  }
  return Launcher(std::move(cfg), *file, o.attach).run(o.duration);
}

} // namespace fb::launch
