// Subscriptions: wake a process when a variable is written (optionally rate-limited) or on a
// period of the blackboard clock. Wake-ups cross processes through futexes on shared words.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>

#include "fb/result.hpp"
#include "fb/types.hpp"

namespace fb {

using Deadline = std::chrono::steady_clock::time_point;
inline Deadline after(std::chrono::nanoseconds d) {
  return std::chrono::steady_clock::now() + d;
}
inline constexpr Deadline kForever = Deadline::max();

// block: futex sleep (lowest CPU); spin: busy-poll the shared word (lowest latency, burns a core);
// adaptive: spin for spin_us, then block.
enum class WaitMode : std::uint8_t { block, spin, adaptive };

enum class Trigger : std::uint8_t {
  on_write,  // every write wakes (coalesced if the subscriber is behind; missed() counts them)
  on_change, // only a write whose value differs from the last one delivered
};

struct OnChange {
  Trigger trigger = Trigger::on_write;
  double max_hz = 0; // 0: no limit; else at most max_hz wakes per second, latest value each time
  WaitMode mode = WaitMode::block;
  std::uint32_t spin_us = 50;
};

// Periodic on the blackboard clock (wall or simulator time). In lockstep, the clock does not pass
// a due time until this subscriber has ack()ed it; lower `order` steps first within one tick. On
// the wall clock, order k's ticks are due k x 2 ms (at most half a period) after the period's, so
// there too a reader steps after the writers of what it reads; tick_ns() includes that offset.
struct Periodic {
  double hz = 10;
  bool lockstep = true;
  int order = 0;
  WaitMode mode = WaitMode::block;
  std::uint32_t spin_us = 50;
  // A write to this variable cuts a wait short (interrupted() is then true): how a component's
  // runtime hears "deactivated" without waiting for its next tick.
  Handle interrupt{};
};

namespace detail {
struct Shared;
}

class Subscription {
public:
  Subscription() = default;
  Subscription(Subscription &&o) noexcept;
  Subscription &operator=(Subscription &&o) noexcept;
  Subscription(const Subscription &) = delete;
  Subscription &operator=(const Subscription &) = delete;
  ~Subscription();

  // Waits for the next wake. true: delivered; false: deadline passed. Error: variable removed,
  // blackboard gone.
  Result<bool> wait(Deadline deadline = kForever);
  // Periodic: this tick's step is done (lets a lockstep clock move on). No-op for on-change.
  void ack();
  // Periodic: changes the rate from the next tick on.
  void set_hz(double hz);
  // Blackboard-clock time of the tick just delivered (periodic), ns.
  std::uint64_t tick_ns() const { return tick_ns_; }
  // On-write: writes coalesced into the last wake. Periodic: ticks skipped because a step overran.
  std::uint64_t missed() const { return missed_; }
  bool valid() const { return shared_ != nullptr; }
  // Periodic: the last wait returned because Periodic::interrupt was written, not for a tick.
  bool interrupted() const { return interrupted_; }

private:
  friend class Blackboard;
  bool interrupt_changed();
  Result<bool> wait_change(Deadline deadline);
  Result<bool> wait_tick(Deadline deadline);
  void release();
  std::shared_ptr<detail::Shared> shared_;
  std::uint32_t slot_ = 0;
  std::uint32_t var_ = 0, var_gen_ = 0;
  bool periodic_ = false;
  OnChange change_;
  Periodic periodic_cfg_;
  std::uint32_t last_notify_ = 0;
  std::uint64_t last_value_hash_ = 0;
  std::int64_t last_delivery_ns_ = 0;
  std::uint64_t tick_ns_ = 0, missed_ = 0;
  std::uint32_t last_interrupt_ = 0;
  bool interrupted_ = false;
};

} // namespace fb
