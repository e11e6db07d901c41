// hoofs-level building blocks: futex wait/wake on words shared between processes, a robust
// process-shared mutex, and the monotonic clock. Never FUTEX_PRIVATE_FLAG: waiters and wakers live
// in different processes (libstdc++'s std::atomic::wait is process-private, hence not used).
#pragma once

#include "fb/os.hpp"
#include <atomic>
#include <chrono>
#include <cstdint>
#include <ctime>
#include <pthread.h>

namespace fb::detail {

inline std::int64_t to_mono_ns(std::chrono::steady_clock::time_point t) {
  // steady_clock is CLOCK_MONOTONIC in libstdc++.
  if (t == std::chrono::steady_clock::time_point::max())
    return INT64_MAX;
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

// Sleeps while *word == expected, until woken or the absolute CLOCK_MONOTONIC deadline (INT64_MAX:
// none). Returns false on timeout. Spurious returns are allowed: callers re-check their condition.
bool futex_wait(std::atomic<std::uint32_t> &word, std::uint32_t expected,
                std::int64_t deadline_mono_ns);
void futex_wake(std::atomic<std::uint32_t> &word, int count = INT32_MAX);

// The spin-wait hint of the CPU we run on: it lets a sibling hyperthread run and saves power.
inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__) || (defined(__arm__) && __ARM_ARCH >= 7)
  asm volatile("yield" ::: "memory");
#else
  std::atomic_signal_fence(std::memory_order_seq_cst); // no hint: at least not optimised away
#endif
}

// pthread robust, process-shared mutex living in shared memory. A holder that dies hands the lock
// to the next locker, which marks it consistent: critical sections are written so that a crash at
// any point leaves the protected data usable.
struct RobustMutex {
  pthread_mutex_t m;
  void init();
  void lock();
  void unlock() { pthread_mutex_unlock(&m); }
};

class LockGuard {
public:
  explicit LockGuard(RobustMutex &m) : m_(m) { m_.lock(); }
  ~LockGuard() { m_.unlock(); }
  LockGuard(const LockGuard &) = delete;
  LockGuard &operator=(const LockGuard &) = delete;

private:
  RobustMutex &m_;
};

} // namespace fb::detail
