// Which Linux facilities this kernel has, probed once per process (see fb/kernel.hpp). A probe
// is a call that fails in a known way where the facility exists: futex_waitv with no futexes is
// EINVAL, pidfd_open of ourselves is a descriptor; ENOSYS means the kernel predates it.
#include "fb/kernel.hpp"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <sys/syscall.h>
#include <unistd.h>

#include "fb/types.hpp"

namespace fb {

namespace {

bool probe_futex_waitv() {
#ifdef SYS_futex_waitv
  long r = syscall(SYS_futex_waitv, nullptr, 0u, 0u, nullptr, 0);
  return !(r == -1 && errno == ENOSYS);
#else
  return false;
#endif
}

bool probe_pidfd() {
#ifdef SYS_pidfd_open
  long fd = syscall(SYS_pidfd_open, getpid(), 0u);
  if (fd >= 0) {
    close(int(fd));
    return true;
  }
  return errno != ENOSYS;
#else
  return false;
#endif
}

// FB_KERNEL_FALLBACK=all | futex_waitv | pidfd (comma-separated): use the fallback even where
// the kernel has the call, so both paths run on one machine (CI runs the suites both ways).
KernelSupport probe() {
  KernelSupport k;
  k.futex_waitv = probe_futex_waitv();
  k.pidfd = probe_pidfd();
  const char *env = std::getenv("FB_KERNEL_FALLBACK");
  if (!env || !*env)
    return k;
  std::string s(env);
  for (std::size_t i = 0; i <= s.size();) {
    std::size_t j = s.find(',', i);
    if (j == std::string::npos)
      j = s.size();
    std::string tok = s.substr(i, j - i);
    if (tok == "all" || tok == "futex_waitv")
      k.futex_waitv = false, k.forced = true;
    if (tok == "all" || tok == "pidfd")
      k.pidfd = false, k.forced = true;
    if (tok != "all" && tok != "futex_waitv" && tok != "pidfd" && !tok.empty())
      std::fprintf(stderr,
                   "followball: FB_KERNEL_FALLBACK: '%s' is not a facility (expected all, "
                   "futex_waitv or pidfd); ignored\n",
                   printable(tok).c_str());
    i = j + 1;
  }
  return k;
}

} // namespace

const KernelSupport &kernel_support() {
  static const KernelSupport k = probe(); // thread-safe once
  return k;
}

std::string kernel_summary() {
  const KernelSupport &k = kernel_support();
  std::string o = std::string("futex_waitv ") + (k.futex_waitv ? "yes" : "no (fallback)") +
                  ", pidfd " + (k.pidfd ? "yes" : "no (fallback)");
  if (k.forced)
    o += ", forced by FB_KERNEL_FALLBACK";
  return o;
}

} // namespace fb
