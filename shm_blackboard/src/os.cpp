#include "fb/os.hpp"

#include <csignal>
#include <fcntl.h>
#include <sys/prctl.h>
#include <unistd.h>

namespace fb {

std::string self_dir() {
  char buf[4096];
  ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0)
    return ".";
  std::string p(buf, std::size_t(n));
  auto slash = p.rfind('/');
  return slash == std::string::npos ? "." : p.substr(0, slash);
}

pid_t spawn(const std::vector<std::string> &argv, const SpawnOptions &o) {
  if (argv.empty())
    return -1;
  std::vector<char *> a;
  a.reserve(argv.size() + 1);
  for (auto &s : argv)
    a.push_back(const_cast<char *>(s.c_str()));
  a.push_back(nullptr);
  // The environment is built before the fork: the child of a threaded parent may not allocate.
  std::vector<char *> env;
  for (auto &e : o.env)
    env.push_back(const_cast<char *>(e.c_str()));
  for (char **e = environ; *e; ++e) {
    std::string_view cur(*e);
    bool replaced = false;
    for (auto &n : o.env)
      replaced |=
          cur.substr(0, cur.find('=') + 1) == std::string_view(n).substr(0, n.find('=') + 1);
    if (!replaced)
      env.push_back(*e);
  }
  env.push_back(nullptr);
  int err_fd = -1;
  if (!o.stderr_to.empty() &&
      (err_fd = open(o.stderr_to.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644)) < 0)
    return -1;
  const pid_t parent = getpid();
  pid_t pid = fork();
  if (pid == 0) {
    if (o.death_signal) {
      prctl(PR_SET_PDEATHSIG, o.death_signal);
      if (getppid() != parent)
        _exit(127); // we died before the prctl: follow at once
    }
    if (o.own_group)
      setpgid(0, 0);
    if (o.stdout_fd >= 0)
      dup2(o.stdout_fd, 1); // dup2 clears close-on-exec on the copy
    if (err_fd >= 0 || o.stderr_fd >= 0)
      dup2(err_fd >= 0 ? err_fd : o.stderr_fd, 2);
    std::signal(SIGPIPE, SIG_DFL);
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr); // a parent blocking signals for sigwait, say
    execve(a[0], a.data(), env.data());
    _exit(127);
  }
  if (pid > 0 && o.own_group)
    setpgid(pid, pid);
  if (err_fd >= 0)
    close(err_fd);
  return pid;
}

} // namespace fb
