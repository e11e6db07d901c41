#include "fb/waitset.hpp"

#include <cerrno>
#include <linux/futex.h>
#include <sys/syscall.h>
#include <thread>
#include <unistd.h>

#include "fb/kernel.hpp"
#include "futex.hpp"
#include "shared.hpp"

namespace fb {

using namespace detail;

WaitSet::WaitSet(const Blackboard &bb) : s_(Access::ptr(bb)) {}

Status WaitSet::attach(Handle h) {
  if (!h.valid() || h.index >= s_->geo.capacity)
    return {Errc::invalid_argument, "WaitSet: invalid handle"};
  for (auto &e : entries_)
    if (e.h == h)
      return {};
  if (entries_.size() >= kCapacity)
    return {Errc::full, "WaitSet: " + std::to_string(kCapacity) + " variables already attached"};
  entries_.push_back({h, s_->var(h.index).notify.load(std::memory_order_acquire)});
  return {};
}

void WaitSet::detach(Handle h) {
  std::erase_if(entries_, [&](const Entry &e) { return e.h == h; });
}

Result<std::vector<Handle>> WaitSet::wait(Deadline deadline) {
  const std::int64_t dl = to_mono_ns(deadline);
  std::vector<Handle> out;
  auto collect = [&] {
    for (auto &e : entries_) {
      VarSlot &v = s_->var(e.h.index);
      std::uint32_t cur = v.notify.load(std::memory_order_seq_cst);
      if (cur != e.last_notify || v.gen.load(std::memory_order_acquire) != e.h.gen) {
        e.last_notify = cur;
        out.push_back(e.h);
      }
    }
    return !out.empty();
  };
#if defined(SYS_futex_waitv) && defined(FUTEX_32) // kernel headers >= 5.16 (a Nao SDK's are 4.4)
  if (!kernel_support().futex_waitv)
    return wait_any(dl, collect, out);
  std::vector<futex_waitv> fw;
  for (;;) {
    if (gone(*s_))
      return gone_error(*s_);
    if (collect())
      return out;
    if (dl != INT64_MAX && mono_ns() >= dl)
      return out;
    // As in Subscription::wait: counted before the re-check, so a writer (notify++, then a
    // waiters load; both seq_cst) cannot slip between them.
    fw.clear();
    for (auto &e : entries_) {
      VarSlot &v = s_->var(e.h.index);
      v.waiters.fetch_add(1, std::memory_order_seq_cst);
      // FUTEX_32 without FUTEX_PRIVATE_FLAG: the writers are other processes.
      fw.push_back({e.last_notify, reinterpret_cast<std::uint64_t>(&v.notify), FUTEX_32, 0});
    }
    bool ready = collect();
    if (!ready && !fw.empty()) {
      timespec ts{}, *tsp = nullptr;
      if (dl != INT64_MAX) {
        ts.tv_sec = dl / 1'000'000'000;
        ts.tv_nsec = dl % 1'000'000'000;
        tsp = &ts;
      }
      syscall(SYS_futex_waitv, fw.data(), unsigned(fw.size()), 0u, tsp, CLOCK_MONOTONIC);
    } else if (!ready) {
      futex_wait(s_->hdr->any_notify, s_->hdr->any_notify.load(), dl); // nothing attached
    }
    for (auto &e : entries_)
      s_->var(e.h.index).waiters.fetch_sub(1, std::memory_order_seq_cst);
    if (ready)
      return out;
  }
#else
  return wait_any(dl, collect, out);
#endif
}

// Without futex_waitv: sleep on the segment-wide word every notify bumps while any_waiters > 0
// (see notify_changed). Counted, then the word read, then the variables re-checked: a write
// after the re-check finds the count and bumps the word, so the futex_wait returns at once.
Result<std::vector<Handle>> WaitSet::wait_any(std::int64_t dl, const std::function<bool()> &collect,
                                              std::vector<Handle> &out) {
  Header &h = *s_->hdr;
  for (;;) {
    if (gone(*s_))
      return gone_error(*s_);
    if (collect())
      return out;
    if (dl != INT64_MAX && mono_ns() >= dl)
      return out;
    h.any_waiters.fetch_add(1, std::memory_order_seq_cst);
    std::uint32_t word = h.any_notify.load(std::memory_order_seq_cst);
    bool ready = collect();
    if (!ready && !gone(*s_))
      futex_wait(h.any_notify, word, dl);
    h.any_waiters.fetch_sub(1, std::memory_order_seq_cst);
    if (ready)
      return out;
  }
}

} // namespace fb
