#include "reaper.hpp"

#include <cerrno>
#include <csignal>
#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <set>

namespace fb::launch {

namespace {

// The guard's life: read pgids (+add, -forget) until EOF, then end every group left. It ignores
// the terminal's and the service manager's signals (fb-launch stops it by closing the pipe), and
// a SIGKILL of itself only loses the guard, never a child.
[[noreturn]] void guard_main(int rd) {
  for (int sg : {SIGINT, SIGTERM, SIGHUP, SIGQUIT})
    std::signal(sg, SIG_IGN);
  std::set<pid_t> groups;
  std::int32_t msg[64];
  for (;;) {
    ssize_t n = ::read(rd, msg, sizeof msg);
    if (n < 0 && errno == EINTR)
      continue;
    if (n <= 0)
      break;
    for (ssize_t i = 0; i < n / ssize_t(sizeof msg[0]); ++i)
      msg[i] > 0 ? (void)groups.insert(msg[i]) : (void)groups.erase(-msg[i]); // set ops
  }
  for (pid_t g : groups)
    ::kill(-g, SIGKILL);
  _exit(0);
}

void send(int fd, std::int32_t v) {
  // 4 bytes into a pipe are written whole (PIPE_BUF); a dead guard gives EPIPE, ignored.
  while (::write(fd, &v, sizeof v) < 0 && errno == EINTR) {
  }
}

} // namespace

Reaper::Reaper() {
  std::signal(SIGPIPE, SIG_IGN); // a dead guard is EPIPE on the next watch(), not our death
  int p[2];
  if (pipe2(p, O_CLOEXEC) != 0)
    return; // no guard: groups still end with a clean stop
  guard_ = fork();
  if (guard_ == 0) {
    ::close(p[1]);
    guard_main(p[0]);
  }
  ::close(p[0]);
  fd_ = guard_ > 0 ? p[1] : (::close(p[1]), -1);
}

Reaper::~Reaper() {
  if (fd_ >= 0)
    ::close(fd_);
  if (guard_ > 0)
    waitpid(guard_, nullptr, 0);
}

void Reaper::watch(pid_t pgid) const {
  if (fd_ >= 0 && pgid > 0)
    send(fd_, pgid);
}

void Reaper::forget(pid_t pgid) const {
  if (fd_ >= 0 && pgid > 0)
    send(fd_, -pgid);
}

void signal_group(pid_t pgid, int sig) {
  if (pgid > 0)
    ::kill(-pgid, sig);
}

} // namespace fb::launch
