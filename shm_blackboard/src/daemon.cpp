// fbd's logic (fb/daemon.hpp): the watch loop, process deaths and hangs, sys/ health, the lock.
#include "fb/daemon.hpp"

#include <cerrno>
#include <csignal>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <map>
#include <memory>
#include <sys/epoll.h>
#include <sys/file.h>
#include <sys/signalfd.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include "fb/activation.hpp"
#include "fb/kernel.hpp"
#include "shared.hpp"
#include "var_access.hpp"

namespace fb {
using namespace fb::detail;

namespace {

// One fbd per process: its name in its log lines, its level, and its blackboard's log ring once
// the segment exists (the lines before go to stderr only).
std::string g_name;
LogLevel g_level = LogLevel::info;
Blackboard *g_bb = nullptr;

void logf(LogLevel l, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
void logf(LogLevel l, const char *fmt, ...) {
  if (l < g_level)
    return;
  char buf[1024];
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  LogLine line;
  line.wall_ns = wall_clock_ns();
  line.level = l;
  line.name = "fbd[" + g_name + "]";
  line.text = buf;
  std::string out = format_line(line);
  std::fwrite(out.data(), 1, out.size(), stderr);
  if (g_bb)
    g_bb->log(l, line.text, "fbd");
}

Result<std::uint64_t> parse_size(const std::string &s) {
  char *end = nullptr;
  errno = 0;
  unsigned long long v = std::strtoull(s.c_str(), &end, 10);
  if (end == s.c_str() || errno)
    return Error{Errc::invalid_argument, ""};
  std::string suf(end);
  if (suf == "" || suf == "B") {
  } else if (suf == "K" || suf == "k" || suf == "KiB") {
    v <<= 10;
  } else if (suf == "M" || suf == "MiB") {
    v <<= 20;
  } else {
    return Error{Errc::invalid_argument, ""};
  }
  return std::uint64_t(v);
}

// -1 with errno ENOSYS on a kernel before 5.3 (or when FB_KERNEL_FALLBACK forces it).
int pidfd_open(pid_t pid) {
#ifdef SYS_pidfd_open // kernel headers >= 5.3
  if (kernel_support().pidfd)
    return int(syscall(SYS_pidfd_open, pid, 0));
#endif
  (void)pid;
  errno = ENOSYS;
  return -1;
}

struct Tracked {
  std::int32_t pid;
  int fd;            // -1: no pidfd (fallback), polled on the 10 ms timer by pid and start time
  std::uint32_t gen; // in the epoll tag: an event queued for a slot's previous process is stale
};

class Daemon {
public:
  Daemon(std::shared_ptr<Shared> s) : s_(std::move(s)), bb_(Access::make(s_)) { g_bb = &bb_; }
  ~Daemon() { g_bb = nullptr; }
  Daemon(const Daemon &) = delete;
  Daemon &operator=(const Daemon &) = delete;

  int run() {
    sigset_t mask = daemon_signals();
    sfd_ = signalfd(-1, &mask, SFD_CLOEXEC); // blocked since main(): none is lost
    tfd_ = timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC);
    itimerspec its{{0, 10'000'000}, {0, 10'000'000}}; // 10 ms: new attachers tracked promptly
    timerfd_settime(tfd_, 0, &its, nullptr);
    ep_ = epoll_create1(EPOLL_CLOEXEC);
    add_fd(sfd_, -1);
    add_fd(tfd_, -2);
    publish_static();
    int ticks = 0;
    for (;;) {
      epoll_event ev[16];
      int n = epoll_wait(ep_, ev, 16, -1);
      for (int i = 0; i < n; ++i) {
        int tag = int(ev[i].data.u64 & 0xffffffff);
        if (tag == -1) {
          signalfd_siginfo si;
          if (read(sfd_, &si, sizeof si) > 0)
            logf(LogLevel::info, "signal %s: shutting down", strsignal(int(si.ssi_signo)));
          return 0;
        }
        if (tag == -2) {
          std::uint64_t exp;
          if (read(tfd_, &exp, sizeof exp) < 0)
            continue;
          track_new();
          poll_untracked();
          check_hung();
          if (++ticks % 10 == 0)
            housekeeping();
          continue;
        }
        on_exit(tag, std::uint32_t(ev[i].data.u64 >> 32));
      }
    }
  }

  // Every waiter of every kind wakes with an error (see liveness.cpp); the segment is removed
  // after this, so nobody can attach to a blackboard that is going away.
  void shutdown() { announce_gone(*s_, kGoneShutdown); }

private:
  void add_fd(int fd, int tag, std::uint32_t gen = 0) {
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.u64 = std::uint64_t(gen) << 32 | std::uint32_t(tag);
    epoll_ctl(ep_, EPOLL_CTL_ADD, fd, &ev);
  }

  void track_new() {
    for (int i = 0; i < kMaxProcesses; ++i) {
      if (i == s_->slot)
        continue;
      ProcSlot &p = s_->proc(i);
      std::uint32_t st = p.state.load(std::memory_order_acquire);
      std::int32_t pid = p.pid.load();
      auto it = tracked_.find(i);
      if (it != tracked_.end() && (st != kProcAlive || it->second.pid != pid)) {
        // Detached cleanly (or the slot was re-used): stop watching the old process.
        if (it->second.fd >= 0)
          close(it->second.fd);
        tracked_.erase(it);
        it = tracked_.end();
        publish_proc(i);
      }
      if (st != kProcAlive || it != tracked_.end())
        continue;
      int fd = pidfd_open(pid);
      if (fd < 0 && errno != ENOSYS) { // gone before we looked
        died(i, pid);
        continue;
      }
      tracked_[i] = {pid, fd, ++gen_};
      if (fd >= 0)
        add_fd(fd, i, gen_);
      logf(LogLevel::info, "attached: %s (pid %d, slot %d)", p.name, pid, i);
      publish_proc(i);
    }
  }

  // A pidfd became readable: that process exited. One epoll_wait can return the timer (whose
  // track_new() may re-use the slot for a new process) and, after it, the old process's exit:
  // the generation in the tag keeps that exit from being taken for the new process's death.
  void on_exit(int slot, std::uint32_t gen) {
    auto it = tracked_.find(slot);
    if (it == tracked_.end() || it->second.gen != gen)
      return;
    Tracked t = it->second;
    if (t.fd >= 0) {
      epoll_ctl(ep_, EPOLL_CTL_DEL, t.fd, nullptr);
      close(t.fd);
    }
    tracked_.erase(it);
    ProcSlot &p = s_->proc(slot);
    if (p.state.load() == kProcAlive && p.pid.load() == t.pid)
      died(slot, t.pid);
  }

  // Without pidfds: a tracked process is dead when its pid is gone or now names another process
  // (its start time differs from the one it registered with).
  void poll_untracked() {
    std::vector<std::pair<int, std::uint32_t>> dead;
    for (auto &[slot, t] : tracked_)
      if (t.fd < 0 && proc_gone(t.pid, s_->proc(slot).start_time.load()))
        dead.emplace_back(slot, t.gen);
    for (auto [slot, gen] : dead)
      on_exit(slot, gen);
  }

  void died(int slot, std::int32_t pid) {
    ProcSlot &p = s_->proc(slot);
    std::uint32_t expect = kProcAlive;
    if (p.pid.load() != pid || !p.state.compare_exchange_strong(expect, kProcDying))
      return;
    std::int64_t t0 = mono_ns();
    Reclaimed r = reclaim(*s_, slot);
    int comps = release_components_of(bb_, slot, pid);
    p.dead_ns.store(std::uint64_t(mono_ns()));
    p.state.store(kProcDead, std::memory_order_release);
    std::uint64_t deaths = s_->hdr->deaths.fetch_add(1) + 1;
    char msg[256];
    std::snprintf(msg, sizeof msg,
                  "pid=%d name=%s reclaimed locks=%d views=%d loans=%d subs=%d components=%d in "
                  "%.3f ms",
                  pid, p.name, r.locks, r.views, r.loans, r.subs, comps,
                  double(mono_ns() - t0) / 1e6);
    logf(LogLevel::warn, "process died: %s", msg);
    (void)bb_.set("sys/procs/deaths", std::int64_t(deaths));
    (void)bb_.set("sys/procs/last_death", std::string(msg));
    publish_proc(slot);
  }

  void publish_proc(int slot) {
    ProcSlot &p = s_->proc(slot);
    std::uint32_t st = p.state.load();
    const char *state = st == kProcAlive  ? (p.hung.load() ? "hung" : "alive")
                        : st == kProcFree ? "detached"
                                          : "dead";
    char buf[160];
    std::snprintf(buf, sizeof buf, "pid=%d name=%s state=%s", p.pid.load(), p.name, state);
    (void)bb_.set("sys/proc/" + std::to_string(slot), std::string(buf));
  }

  void publish_static() {
    Header &h = *s_->hdr;
    (void)bb_.set("sys/clock", std::string(h.clock_external ? "external" : "wall"));
    (void)bb_.set("sys/vars/capacity", std::int64_t(h.user_capacity));
    (void)bb_.set("sys/pid", std::int64_t(getpid()));
    for (std::uint32_t p = 0; p < h.pool_count; ++p) {
      std::string base = "sys/pool/" + std::to_string(p) + "/";
      (void)bb_.set(base + "chunk_size", std::int64_t(h.pools[p].chunk_size));
      (void)bb_.set(base + "count", std::int64_t(h.pools[p].count));
    }
    housekeeping();
  }

  void housekeeping() {
    Header &h = *s_->hdr;
    int freed = sweep(*s_);
    if (freed)
      logf(LogLevel::info, "sweep freed %d orphaned chunk(s)", freed);
    std::int64_t now = mono_ns();
    int alive = 0;
    for (int i = 0; i < kMaxProcesses; ++i)
      alive += s_->proc(i).state.load() == kProcAlive;
    log_overrides();
    (void)bb_.set("sys/uptime_s", double(now - h.epoch_mono_ns) / 1e9);
    (void)bb_.set("sys/clock_ns", std::int64_t(s_->now()));
    (void)bb_.set("sys/vars/used", std::int64_t(h.vars_used.load() - h.sys_vars_used.load()));
    (void)bb_.set("sys/procs/attached", std::int64_t(alive));
    for (std::uint32_t p = 0; p < h.pool_count; ++p) {
      std::int64_t used = 0;
      for (std::uint32_t k = 0; k < h.pools[p].count; ++k)
        used += meta_state(s_->chunk(h.pools[p].first_chunk + k).meta.load()) != kChunkFree;
      (void)bb_.set("sys/pool/" + std::to_string(p) + "/used", used);
    }
  }

  // On the wall clock a process is hung when its last heartbeat is older than its timeout. On an
  // external clock a component waits for ticks as long as the driver takes, so there it is hung
  // when it has owed a lockstep tick (due and released) for longer than its timeout.
  bool owes_tick(int slot) const {
    const Header &h = *s_->hdr;
    std::uint64_t now = h.clock_now.load();
    std::int32_t released = h.release_order.load();
    for (std::uint32_t i = 0; i < kMaxSubs; ++i) {
      const SubSlot &sub = s_->sub(i);
      if (sub.owner.load() != std::uint32_t(slot + 1) || sub.kind.load() != kSubPeriodic ||
          !sub.lockstep.load())
        continue;
      if (sub.next_due_ns.load() <= now && sub.order.load() <= released &&
          sub.joined_phase.load() != h.release_phase.load())
        return true;
    }
    return false;
  }

  void check_hung() {
    std::int64_t now = mono_ns();
    for (int i = 0; i < kMaxProcesses; ++i) {
      ProcSlot &p = s_->proc(i);
      if (p.state.load() != kProcAlive) {
        owed_since_[i] = 0;
        continue;
      }
      std::uint32_t to = p.heartbeat_timeout_ms.load();
      std::int64_t since = std::int64_t(p.heartbeat_ns.load());
      if (to && s_->hdr->clock_external) {
        if (!owes_tick(i))
          owed_since_[i] = 0;
        else if (!owed_since_[i])
          owed_since_[i] = now;
        since = owed_since_[i] ? std::max(since, owed_since_[i]) : now;
      }
      bool hung = to && now - since > std::int64_t(to) * 1'000'000;
      if (hung == bool(p.hung.load()))
        continue;
      p.hung.store(hung);
      std::int32_t pid = p.pid.load();
      int n = hung ? suspend_actuators_of(bb_, i, pid) : resume_actuators_of(bb_, i, pid);
      logf(LogLevel::warn, "%s (pid %d) %s%s", p.name, pid,
           hung ? "missed its heartbeat: hung" : "recovered",
           n ? (hung ? "; its actuators are at their safe values and released"
                     : "; its actuators are given back")
             : "");
      publish_proc(i);
    }
  }

  void log_overrides() {
    const auto *acts = s_->acts();
    for (int a = 0; a < kMaxActuators; ++a) {
      std::uint64_t n =
          std::atomic_ref<std::uint64_t>(const_cast<std::uint64_t &>(acts[a].overrides)).load();
      if (n == overrides_[a])
        continue;
      overrides_[a] = n;
      logf(LogLevel::warn, "operator override of actuator '%.*s' by %.*s (%llu so far)",
           int(sizeof acts[a].name), acts[a].name, int(sizeof acts[a].override_by),
           acts[a].override_by, (unsigned long long)n);
    }
  }

  std::shared_ptr<Shared> s_;
  Blackboard bb_;
  std::int64_t owed_since_[kMaxProcesses] = {};
  std::uint64_t overrides_[kMaxActuators] = {};
  int sfd_ = -1, tfd_ = -1, ep_ = -1;
  std::map<int, Tracked> tracked_;
  std::uint32_t gen_ = 0;
};

// One fbd per name: an flock the kernel drops when we die, so a crashed fbd never blocks the next
// one, and a live one is never displaced. /dev/shm is everyone's: the lock file is opened without
// following symlinks (a planted link must not make root truncate another file), must be a regular
// file of ours, and is 0600 (nobody else can open it to hold the lock). Its content, a pid, is
// printed only as a number: it may have been written by someone else.
int open_lock(const std::string &lock_path, const std::string &name) {
  int lfd = open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0600);
  if (lfd < 0) {
    std::fprintf(stderr, "fbd: cannot open %s: %s%s\n", lock_path.c_str(), std::strerror(errno),
                 errno == ELOOP ? " (a symbolic link: remove it)" : "");
    return -1;
  }
  struct stat sb {};
  fstat(lfd, &sb);
  if (!S_ISREG(sb.st_mode) || sb.st_uid != geteuid()) {
    std::fprintf(stderr,
                 "fbd: %s is %s (uid %u); refusing to use it: remove it or pick another "
                 "name\n",
                 lock_path.c_str(),
                 S_ISREG(sb.st_mode) ? "someone else's file" : "not a regular file",
                 unsigned(sb.st_uid));
    close(lfd);
    return -1;
  }
  fchmod(lfd, 0600);
  if (flock(lfd, LOCK_EX | LOCK_NB) != 0) {
    char buf[24] = {};
    long pid = 0;
    if (pread(lfd, buf, sizeof buf - 1, 0) > 0)
      pid = std::strtol(buf, nullptr, 10);
    std::string who = pid > 0 ? "pid " + std::to_string(pid) : "pid unknown";
    std::fprintf(stderr,
                 "fbd: blackboard '%s' already has a live fbd (%s); refusing to start "
                 "a second one\n",
                 name.c_str(), who.c_str());
    close(lfd);
    return -1;
  }
  std::string pidtxt = std::to_string(getpid());
  if (ftruncate(lfd, 0) != 0 || pwrite(lfd, pidtxt.data(), pidtxt.size(), 0) < 0) {
  }
  return lfd;
}

// The options as a SegmentConfig; false after one line on stderr naming the bad option.
bool segment_config(const DaemonOptions &o, SegmentConfig &cfg) {
  if (auto st = validate_blackboard_name(o.name); !st) {
    std::fprintf(stderr, "fbd: %s\n", st.message().c_str());
    return false;
  }
  cfg.capacity = o.capacity;
  cfg.external_clock = o.external_clock;
  cfg.max_attach_per_process = o.max_attach_per_process;
  char *end = nullptr;
  unsigned long mode = std::strtoul(o.mode.c_str(), &end, 8);
  if (end == o.mode.c_str() || *end || mode > 0777) {
    std::fprintf(stderr, "fbd: bad --mode '%s': expected octal permissions like 0660\n",
                 o.mode.c_str());
    return false;
  }
  cfg.mode = unsigned(mode);
  std::vector<std::string> pools = o.pools;
  if (pools.empty())
    pools = {"4K:64", "1M:16"};
  for (auto &p : pools) {
    auto colon = p.find(':');
    auto size = colon == std::string::npos ? Result<std::uint64_t>(Errc::invalid_argument, "")
                                           : parse_size(p.substr(0, colon));
    char *e2 = nullptr;
    unsigned long count =
        colon == std::string::npos ? 0 : std::strtoul(p.c_str() + colon + 1, &e2, 10);
    if (!size || *size == 0 || *size > (1ull << 30) || count == 0 || count > 65536 || !e2 || *e2 ||
        cfg.pools.size() >= std::size_t(kMaxPools)) {
      std::fprintf(stderr,
                   "fbd: bad --pool '%s': expected SIZE:COUNT, SIZE 1..1G bytes (K/M allowed), "
                   "COUNT 1..65536, at most %d pools\n",
                   p.c_str(), kMaxPools);
      return false;
    }
    cfg.pools.emplace_back(*size, std::uint32_t(count));
  }
  return true;
}

} // namespace

sigset_t daemon_signals() {
  sigset_t mask;
  sigemptyset(&mask);
  for (int sg : {SIGINT, SIGTERM, SIGHUP, SIGQUIT})
    sigaddset(&mask, sg);
  return mask;
}

int run_daemon(const DaemonOptions &o) {
  g_name = o.name;
  g_level = o.log_level;
  SegmentConfig cfg;
  if (!segment_config(o, cfg))
    return 1;
  const std::string &name = o.name;
  // One fbd per name: an flock the kernel drops when we die, so a crashed fbd never blocks the
  // next one, and a live one is never displaced.
  std::string lock_path = segment_path(name) + ".lock";
  int lfd = open_lock(lock_path, name);
  if (lfd < 0)
    return 1;
  std::string path = segment_path(name);
  if (access(path.c_str(), F_OK) == 0) {
    logf(LogLevel::warn, "replacing the stale segment %s left by a dead fbd", path.c_str());
    unlink(path.c_str());
  }
  auto s = create_segment(name, cfg);
  if (!s) {
    std::fprintf(stderr, "fbd: %s\n", s.message().c_str());
    return 1;
  }
  std::string pool_txt;
  for (auto &[sz, n] : cfg.pools)
    pool_txt += " " + std::to_string(sz) + "x" + std::to_string(n);
  int rc;
  {
    Daemon d(*s);
    logf(LogLevel::info, "ready: %s, %u variables, pools%s, clock %s, %.1f MiB, mode %04o",
         path.c_str(), o.capacity, pool_txt.c_str(), o.external_clock ? "external" : "wall",
         double((*s)->size) / 1048576.0, cfg.mode);
    logf(LogLevel::info, "kernel: %s", kernel_summary().c_str());
    rc = d.run();
    d.shutdown();
  }
  unlink(path.c_str());
  unlink(lock_path.c_str());
  logf(LogLevel::info, "segment removed; bye");
  return rc;
}

} // namespace fb
