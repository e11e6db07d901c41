// The Linux facilities the runtime uses beyond a 4.4 kernel (a Nao V6 runs 4.4), and the
// fallbacks it takes where they are missing, chosen at run time:
//
//   futex_waitv (5.16): a WaitSet sleeps on all its variables at once. Fallback: it sleeps on one
//     segment-wide word that every write bumps while such a waiter exists (one extra load per
//     write otherwise; the waiter wakes for unrelated writes too and re-checks its own).
//   pidfd_open (5.3): fbd and every attachment learn of a death from a descriptor. Fallback: they
//     check the pid and its start time (pid reuse) every 10 ms (fbd) or 20 ms (attachments).
//
// FB_KERNEL_FALLBACK=all|futex_waitv|pidfd forces the fallback where the kernel has the call.
#pragma once

#include <string>

namespace fb {

struct KernelSupport {
  bool futex_waitv = false;
  bool pidfd = false;
  bool forced = false; // FB_KERNEL_FALLBACK turned something off
};

// Probed once per process.
const KernelSupport &kernel_support();
// "futex_waitv yes, pidfd no (fallback)[, forced by FB_KERNEL_FALLBACK]": fbd logs it at start.
std::string kernel_summary();

} // namespace fb
