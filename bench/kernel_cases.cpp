// The kernel fallbacks (fb/kernel.hpp) beside the calls they stand in for, in one run:
//   waitset_wake_8B: a WaitSet echo in its own process (fb-bench-waitset-echo), with
//     futex_waitv or, FB_KERNEL_FALLBACK=futex_waitv, on the segment-wide word;
//   death_seen: kill -9 of an attached process until fbd has counted it (sys/procs/deaths),
//     with a pidfd or, FB_KERNEL_FALLBACK=pidfd, by its 10 ms pid poll.
#include <csignal>
#include <cstdlib>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include "bench.hpp"

namespace fbbench {

namespace {

// Sets FB_KERNEL_FALLBACK for the processes started while it lives.
struct ForcedFallback {
  explicit ForcedFallback(const char *what) {
    if (what)
      setenv("FB_KERNEL_FALLBACK", what, 1);
  }
  ~ForcedFallback() { unsetenv("FB_KERNEL_FALLBACK"); }
};

Stats waitset_wake(const std::string &bin_dir, const char *fallback) {
  FbdProc fbd(bin_dir, {}, fallback ? "wsf" : "ws");
  auto bb = fb::Blackboard::attach(fbd.name, "pinger").value();
  auto ping = bb.declare("Ping/x", fb::Type::int64).value();
  auto pong = bb.declare("Pong/x", fb::Type::int64).value();
  auto ready = bb.declare("Echo/ready", fb::Type::int64).value();
  const std::int64_t total = g_rounds + g_warmup;
  std::vector<double> rtt;
  {
    ForcedFallback env(fallback);
    Proc echo({bin_dir + "/fb-bench-waitset-echo", fbd.name, std::to_string(total)});
    (void)bb.wait_for_change("Echo/ready", 0, fb::after(std::chrono::seconds(10)));
    if (bb.read_as<std::int64_t>(ready)->value != 1)
      return summarize({}, "waitset_wake_8B", "?", "us", "echo did not start");
    fb::OnChange policy{fb::Trigger::on_write, 0, fb::WaitMode::block, 50};
    auto sub = bb.subscribe(pong, policy).value();
    pin(0);
    for (std::int64_t k = 1; k <= total; ++k) {
      std::int64_t t0 = now_ns();
      (void)bb.write(ping, k);
      while (bb.read_as<std::int64_t>(pong)->value != k)
        if (!sub.wait(fb::after(std::chrono::seconds(5))))
          break;
      if (k > g_warmup)
        rtt.push_back(double(now_ns() - t0) / 1000.0);
    }
  }
  return summarize(rtt, "waitset_wake_8B", fallback ? "fb-waitset-fallback" : "fb-futex_waitv",
                   "us",
                   method_rtt() + "; write Ping/x, a WaitSet of 5 variables in another process "
                                  "wakes, writes Pong/x, subscription wake");
}

// Until fbd's sys/proc/SLOT names the process (it is tracking it), or 5 s.
bool tracked(fb::Blackboard &bb, pid_t pid) {
  int slot = -1;
  for (auto &p : bb.processes())
    if (p.pid == pid)
      slot = p.slot;
  if (slot < 0)
    return false;
  const std::string var = "sys/proc/" + std::to_string(slot);
  const std::string want = "pid=" + std::to_string(pid) + " ";
  auto dl = fb::after(std::chrono::seconds(5));
  while (std::chrono::steady_clock::now() < dl) {
    auto v = bb.get(var);
    if (v && v->seq && fb::to_string(v->value).rfind(want, 0) == 0)
      return true;
    if (!bb.wait_for_change(var, v ? v->seq : 0, dl) && v)
      return false; // timed out (a missing variable is retried: not declared yet)
    if (!v)
      usleep(1000);
  }
  return false;
}

// fbd's death count; 0 before the first death (declared, or not yet, but never written).
std::int64_t deaths(fb::Blackboard &bb) {
  auto v = bb.get("sys/procs/deaths");
  const auto *n = v && v->seq ? std::get_if<std::int64_t>(&v->value) : nullptr;
  return n ? *n : 0;
}

Stats death_seen(const std::string &bin_dir, const char *fallback, int n) {
  std::vector<double> ms;
  ForcedFallback env(fallback); // fbd is started under it
  FbdProc fbd(bin_dir, {}, fallback ? "dsf" : "ds");
  auto bb = fb::Blackboard::attach(fbd.name, "watcher").value();
  // Round 0 is not timed: sys/procs/deaths exists only after the first death.
  for (int i = 0; i <= n; ++i) {
    std::int64_t want = deaths(bb) + 1;
    int ready[2];
    if (pipe(ready) != 0)
      break;
    pid_t child = fork();
    if (child == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL); // never outlive the bench (a pipe held open stalls ctest)
      auto b = fb::Blackboard::attach(fbd.name, "victim");
      char c = 1;
      if (!b || write(ready[1], &c, 1) != 1)
        _exit(1);
      pause();
      _exit(0);
    }
    char c;
    bool up = read(ready[0], &c, 1) == 1;
    close(ready[0]);
    close(ready[1]);
    // fbd tracks a new attacher on its 10 ms timer and then publishes sys/proc/SLOT: wait for
    // that, so only the death is timed.
    up = up && tracked(bb, child);
    std::int64_t t0 = now_ns();
    kill(child, SIGKILL);
    bool counted = false;
    for (auto dl = fb::after(std::chrono::seconds(5));
         !counted && std::chrono::steady_clock::now() < dl;) {
      auto got = bb.get("sys/procs/deaths");
      counted = deaths(bb) >= want;
      if (!counted && got)
        (void)bb.wait_for_change("sys/procs/deaths", got->seq, dl);
      else if (!counted)
        usleep(100); // not declared yet (round 0)
    }
    std::int64_t t1 = now_ns();
    waitpid(child, nullptr, 0);
    if (up && counted && i > 0)
      ms.push_back(double(t1 - t0) / 1e6);
  }
  return summarize(ms, "death_seen", fallback ? "fbd-pid-poll" : "fbd-pidfd", "ms",
                   "kill -9 of an attached, idle process until sys/procs/deaths moves "
                   "(CLOCK_MONOTONIC, wait_for_change)");
}

} // namespace

std::vector<Stats> kernel_cases(const std::string &bin_dir, bool quick) {
  std::vector<Stats> out;
  for (const char *f : {static_cast<const char *>(nullptr), "futex_waitv"})
    out.push_back(waitset_wake(bin_dir, f));
  for (const char *f : {static_cast<const char *>(nullptr), "pidfd"})
    out.push_back(death_seen(bin_dir, f, quick ? 5 : 40));
  return out;
}

} // namespace fbbench
