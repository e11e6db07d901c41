// The operating system, once (Cyclone's ddsrt in small): the monotonic clock, this program's own
// folder (where its sibling programs are), and starting a child that cannot outlive us. Linux.
#pragma once

#include <cstdint>
#include <ctime>
#include <string>
#include <string_view>
#include <sys/types.h>
#include <vector>

namespace fb {

// CLOCK_MONOTONIC in ns (what std::chrono::steady_clock reads in libstdc++, and what Deadline
// and the futexes count in): rate caps, timeouts, throttles.
inline std::int64_t mono_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// The folder of this process's executable (/proc/self/exe's), without a trailing '/'; "." if it
// cannot be read. fb-launch starts components from it, fbctl its fb-<verb> tools.
std::string self_dir();

struct SpawnOptions {
  // Sent to the child when the thread that spawned it ends (PR_SET_PDEATHSIG follows the thread,
  // not the process: spawn from one that lives as long as the child should, and at least until
  // the child has exec'd); 0: none.
  int death_signal = 0;
  // The child leads a process group of its own (set on both sides of the fork, so it holds
  // before either runs on): stopping it signals the group, its own children too.
  bool own_group = false;
  // A descriptor the child's stdout is (a pipe's write end, say); -1: ours.
  int stdout_fd = -1;
  // A descriptor the child's stderr is, or a file it is appended to (created 0644); neither: ours.
  int stderr_fd = -1;
  std::string stderr_to;
  // NAME=VALUE entries set in the child's environment (the rest is ours).
  std::vector<std::string> env;
};

// fork + exec of argv[0] (a path) with argv: the child starts with no blocked signal and SIGPIPE
// at its default, whatever we block or ignore. fork + exec rather than posix_spawn: only so can
// the child ask to die with us. Only async-signal-safe calls between the two. Returns the child's
// pid, or -1 (fork failed, or stderr_to cannot be opened); a child that cannot exec exits 127.
pid_t spawn(const std::vector<std::string> &argv, const SpawnOptions &o = {});

} // namespace fb
