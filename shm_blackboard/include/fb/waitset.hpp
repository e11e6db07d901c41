// fb::WaitSet: one thread waits for writes to any of up to 128 variables (iceoryx's WaitSet, for
// bridges, loggers and recorders that follow many variables): one futex_waitv(2) call on the
// variables' notify words, so an idle WaitSet costs nothing and a write wakes it at once. On a
// kernel without futex_waitv (< 5.16) it sleeps on one segment-wide word instead (fb/kernel.hpp).
//
//   fb::WaitSet ws(bb);
//   ws.attach(h1); ws.attach(h2);
//   for (fb::Handle h : ws.wait(fb::after(100ms)).value()) handle(bb.read(h));
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "fb/blackboard.hpp"

namespace fb {

class WaitSet {
public:
  static constexpr std::size_t kCapacity = 128; // futex_waitv's limit (FUTEX_WAITV_MAX)

  explicit WaitSet(const Blackboard &bb);
  WaitSet(WaitSet &&) noexcept = default;
  WaitSet &operator=(WaitSet &&) noexcept = default;

  // Writes after attach() count. Errc::full beyond kCapacity; attaching twice is a no-op.
  Status attach(Handle h);
  void detach(Handle h);
  std::size_t size() const { return entries_.size(); }

  // Blocks until an attached variable was written (a linked source's write counts) or removed
  // since the last wait() that returned it. Returns those handles, in attach order; empty when
  // the deadline passed first. Error: the blackboard shut down.
  Result<std::vector<Handle>> wait(Deadline deadline = kForever);

private:
  Result<std::vector<Handle>> wait_any(std::int64_t deadline_mono_ns,
                                       const std::function<bool()> &collect,
                                       std::vector<Handle> &out);
  struct Entry {
    Handle h;
    std::uint32_t last_notify;
  };
  std::shared_ptr<detail::Shared> s_;
  std::vector<Entry> entries_;
};

} // namespace fb
