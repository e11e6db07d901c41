// Daemon liveness: every attachment learns within milliseconds that its fbd died, and every
// waiter on the segment (subscriptions, the lockstep clock, WaitSets, wait_for_change) wakes.
//
// Why a watcher thread per attachment and not a check in every wait: a process blocked in a
// futex on a variable nobody will ever write again cannot notice anything by itself; someone
// must write the words it sleeps on. fbd cannot do it once it is dead, so each attached process
// watches fbd through a pidfd (no polling, no pid-reuse race: the pidfd names the process, and
// its start time is checked after opening it) and, on the death, marks the segment gone
// (hdr->shutdown = kGoneDied) and wakes every futex word in it. One watcher is enough to wake
// every process; each does it, so a frozen one does not matter. Kernels without pidfd_open
// (< 5.3, the Nao's 4.4) fall back to checking the pid every 20 ms, in that thread only.
#include <cerrno>
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/eventfd.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <memory>

#include "fb/kernel.hpp"
#include "shared.hpp"

namespace fb::detail {

namespace {
int pidfd_open_(pid_t pid) {
#ifdef SYS_pidfd_open
  return int(syscall(SYS_pidfd_open, pid, 0));
#else
  errno = ENOSYS;
  return -1;
#endif
}
} // namespace

std::string gone_message(const Shared &s) {
  std::uint32_t why = s.hdr->shutdown.load(std::memory_order_acquire);
  std::string pid = std::to_string(s.hdr->daemon_pid);
  if (why == kGoneDied)
    return "blackboard '" + s.bb_name + "' is gone: fbd (pid " + pid + ") died";
  return "blackboard '" + s.bb_name + "' is gone: fbd (pid " + pid + ") shut down";
}

Error gone_error(const Shared &s) {
  return Error{Errc::no_daemon, gone_message(s)};
}

void wake_everyone(Shared &s) {
  Header &h = *s.hdr;
  // Each word is bumped before the wake, so a waiter between its check and its futex_wait
  // returns at once instead of sleeping on a value that will never change again.
  for (std::uint32_t i = 0; i < s.geo.capacity; ++i) {
    s.var(i).notify.fetch_add(1, std::memory_order_seq_cst);
    futex_wake(s.var(i).notify);
  }
  nudge_clock_waiters(s);
  h.ack.fetch_add(1, std::memory_order_seq_cst);
  futex_wake(h.ack);
  h.any_notify.fetch_add(1, std::memory_order_seq_cst);
  futex_wake(h.any_notify);
  h.log_notify.fetch_add(1, std::memory_order_seq_cst);
  futex_wake(h.log_notify);
}

void announce_gone(Shared &s, std::uint32_t why) {
  std::uint32_t expect = 0;
  s.hdr->shutdown.compare_exchange_strong(expect, why, std::memory_order_seq_cst);
  futex_wake(s.hdr->shutdown); // Blackboard::wait_gone sleeps on it
  wake_everyone(s);
}

struct DaemonWatch {
  Shared *s = nullptr;
  pthread_t thread{};
  pid_t creator = 0; // a fork()ed child has no watcher thread: it must not join one
  int pidfd = -1, stop_fd = -1;
  std::atomic<bool> started{false};

  static void *main(void *arg) {
    auto *w = static_cast<DaemonWatch *>(arg);
    w->run();
    return nullptr;
  }

  bool daemon_dead() const {
    const Header &h = *s->hdr;
    return proc_gone(h.daemon_pid, h.daemon_start_time);
  }

  void run() {
    started.store(true, std::memory_order_release);
    pollfd fds[2] = {{stop_fd, POLLIN, 0}, {pidfd, POLLIN, 0}};
    for (;;) {
      if (s->hdr->shutdown.load(std::memory_order_acquire)) {
        wake_everyone(*s); // fbd's own wake may have raced with a waiter of ours: once more
        return;
      }
      int n = poll(fds, pidfd >= 0 ? 2 : 1, pidfd >= 0 ? -1 : 20);
      if (n < 0 && errno == EINTR)
        continue;
      if (fds[0].revents)
        return; // detaching
      if ((pidfd >= 0 && fds[1].revents) || (pidfd < 0 && daemon_dead())) {
        announce_gone(*s, kGoneDied);
        return;
      }
    }
  }
};

void start_watch(Shared &s) {
  auto w = std::make_unique<DaemonWatch>();
  w->s = &s;
  w->creator = getpid();
  w->stop_fd = eventfd(0, EFD_CLOEXEC);
  w->pidfd = kernel_support().pidfd ? pidfd_open_(s.hdr->daemon_pid) : -1;
  // Opened after open_segment() checked the pid's start time; check again now that the pidfd
  // pins the process, so a pid reused in between is never taken for our fbd.
  if (w->pidfd >= 0 && w->daemon_dead())
    announce_gone(s, kGoneDied);
  if (w->stop_fd < 0 || pthread_create(&w->thread, nullptr, &DaemonWatch::main, w.get()) != 0) {
    if (w->pidfd >= 0)
      close(w->pidfd);
    if (w->stop_fd >= 0)
      close(w->stop_fd);
    return; // no watcher: waits still end on fbd's own shutdown wake
  }
  // Not until the thread is up: a process that fork()s right after attaching (tests, demos do)
  // must not fork while the new thread is still inside the C library's or a sanitizer's thread
  // start-up, holding locks the child would inherit locked.
  while (!w->started.load(std::memory_order_acquire))
    sched_yield();
  s.watch = w.release();
}

void stop_watch(Shared &s) {
  if (!s.watch)
    return;
  DaemonWatch &w = *s.watch;
  if (w.creator == getpid()) {
    std::uint64_t one = 1;
    if (write(w.stop_fd, &one, sizeof one) < 0) {
    }
    pthread_join(w.thread, nullptr);
  }
  if (w.pidfd >= 0)
    close(w.pidfd);
  close(w.stop_fd);
  delete s.watch;
  s.watch = nullptr;
}

} // namespace fb::detail
