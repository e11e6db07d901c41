#include "futex.hpp"

#include <cerrno>
#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace fb::detail {

bool futex_wait(std::atomic<std::uint32_t> &word, std::uint32_t expected,
                std::int64_t deadline_mono_ns) {
  timespec ts{};
  timespec *tsp = nullptr;
  if (deadline_mono_ns != INT64_MAX) {
    if (deadline_mono_ns < 0)
      deadline_mono_ns = 0;
    ts.tv_sec = deadline_mono_ns / 1'000'000'000;
    ts.tv_nsec = deadline_mono_ns % 1'000'000'000;
    tsp = &ts;
  }
  // FUTEX_WAIT_BITSET takes an absolute CLOCK_MONOTONIC timeout, so retries keep one deadline.
  long r = syscall(SYS_futex, reinterpret_cast<std::uint32_t *>(&word), FUTEX_WAIT_BITSET, expected,
                   tsp, nullptr, FUTEX_BITSET_MATCH_ANY);
  if (r == -1 && errno == ETIMEDOUT)
    return false;
  return true;
}

void futex_wake(std::atomic<std::uint32_t> &word, int count) {
  syscall(SYS_futex, reinterpret_cast<std::uint32_t *>(&word), FUTEX_WAKE, count, nullptr, nullptr,
          0);
}

void RobustMutex::init() {
  pthread_mutexattr_t a;
  pthread_mutexattr_init(&a);
  pthread_mutexattr_setpshared(&a, PTHREAD_PROCESS_SHARED);
  pthread_mutexattr_setrobust(&a, PTHREAD_MUTEX_ROBUST);
  pthread_mutex_init(&m, &a);
  pthread_mutexattr_destroy(&a);
}

void RobustMutex::lock() {
  int r = pthread_mutex_lock(&m);
  if (r == EOWNERDEAD)
    pthread_mutex_consistent(&m);
}

} // namespace fb::detail
