// The process groups fb-launch started, and the guard that ends them when fb-launch ends.
//
// Each [[process]] and component runs as the leader of its own process group, so that what it
// forks (a wrapper script's children) is stopped with it: a signal goes to the whole group.
// PR_SET_PDEATHSIG covers only the direct child when fb-launch is killed with -9, so a small
// guard process, forked first, holds the read end of a pipe only fb-launch writes to: it learns
// each group as it starts, and when the pipe closes (fb-launch exited, crashed or was killed) it
// SIGKILLs every group still listed.
#pragma once

#include <sys/types.h>

namespace fb::launch {

class Reaper {
public:
  // Forks the guard. Call before any thread exists (it forks without exec).
  Reaper();
  ~Reaper(); // closes the pipe: the guard kills what is left and exits
  Reaper(const Reaper &) = delete;
  Reaper &operator=(const Reaper &) = delete;

  // The guard now ends group pgid with fb-launch; forget() once the group is known to be empty.
  void watch(pid_t pgid) const;
  void forget(pid_t pgid) const;

private:
  int fd_ = -1;
  pid_t guard_ = -1;
};

// Signals a whole group (its leader and whatever it forked); ESRCH (no such group) is fine.
void signal_group(pid_t pgid, int sig);

} // namespace fb::launch
