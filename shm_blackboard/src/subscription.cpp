#include "fb/subscription.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <sys/prctl.h>

#include "shared.hpp"
#include "var_access.hpp"

namespace fb {
using namespace detail;

static std::uint64_t value_hash(const Shared &s, std::uint32_t idx, std::uint32_t gen) {
  auto r = read_sample(s, Handle{idx, gen}, 0);
  if (!r)
    return 0;
  std::string txt = to_string(r->value);
  if (std::holds_alternative<BlobRef>(r->value))
    txt += "#" + std::to_string(r->seq);
  std::uint64_t h = 1469598103934665603ull ^ r->value.index();
  for (unsigned char c : txt)
    h = (h ^ c) * 1099511628211ull;
  return h;
}

static void sleep_until_mono(std::int64_t t) {
  timespec ts{time_t(t / 1'000'000'000), long(t % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

static constexpr std::int64_t kStaggerNs = 2'000'000; // per step-order rank, wall clock

static std::uint64_t period_of(double hz) {
  return std::uint64_t(std::llround(1e9 / hz));
}

Subscription::Subscription(Subscription &&o) noexcept {
  *this = std::move(o);
}
Subscription &Subscription::operator=(Subscription &&o) noexcept {
  if (this != &o) {
    release();
    shared_ = std::move(o.shared_);
    slot_ = o.slot_;
    var_ = o.var_;
    var_gen_ = o.var_gen_;
    periodic_ = o.periodic_;
    change_ = o.change_;
    periodic_cfg_ = o.periodic_cfg_;
    last_notify_ = o.last_notify_;
    last_value_hash_ = o.last_value_hash_;
    last_delivery_ns_ = o.last_delivery_ns_;
    tick_ns_ = o.tick_ns_;
    missed_ = o.missed_;
    last_interrupt_ = o.last_interrupt_;
    interrupted_ = o.interrupted_;
    o.shared_.reset();
  }
  return *this;
}
Subscription::~Subscription() {
  release();
}

void Subscription::release() {
  if (!shared_)
    return;
  SubSlot &sub = shared_->sub(slot_);
  sub.owner.store(0, std::memory_order_release);
  if (periodic_) {
    shared_->hdr->ack.fetch_add(1);
    futex_wake(shared_->hdr->ack);
  }
  shared_.reset();
}

static Result<std::uint32_t> alloc_sub(Shared &s) {
  LockGuard g(s.hdr->meta_lock);
  for (std::uint32_t i = 0; i < kMaxSubs; ++i) {
    SubSlot &sub = s.sub(i);
    if (sub.owner.load() == 0) {
      sub.kind.store(0);
      sub.waiting.store(0);
      sub.delivered.store(0);
      sub.owner.store(std::uint32_t(s.slot + 1));
      return i;
    }
  }
  return Error{Errc::full, "blackboard '" + s.bb_name + "': all " + std::to_string(kMaxSubs) +
                               " subscriptions are in use"};
}

Result<Subscription> Blackboard::subscribe(Handle h, OnChange policy) {
  if (auto e = check_handle(*s_, h); !e)
    return e.error();
  VarSlot &v = s_->var(h.index);
  if (v.gen.load(std::memory_order_acquire) != h.gen)
    return removed_error(*s_, h).error();
  if (!(policy.max_hz >= 0) || std::isinf(policy.max_hz))
    return Error{Errc::invalid_argument, "subscribe: max_hz must be >= 0 (0 = no limit)"};
  auto slot = alloc_sub(*s_);
  if (!slot)
    return slot.error();
  SubSlot &sub = s_->sub(*slot);
  sub.var.store(h.index);
  sub.kind.store(kSubChange);
  Subscription out;
  out.shared_ = s_;
  out.slot_ = *slot;
  out.var_ = h.index;
  out.var_gen_ = h.gen;
  out.change_ = policy;
  out.last_notify_ = v.notify.load(std::memory_order_acquire);
  if (policy.trigger == Trigger::on_change)
    out.last_value_hash_ = value_hash(*s_, h.index, h.gen);
  return out;
}

Result<Subscription> Blackboard::subscribe_periodic(Periodic policy) {
  if (!(policy.hz > 0) || policy.hz > 1e6)
    return Error{Errc::invalid_argument, "subscribe_periodic: hz must be in (0, 1e6]"};
  auto slot = alloc_sub(*s_);
  if (!slot)
    return slot.error();
  SubSlot &sub = s_->sub(*slot);
  sub.period_ns.store(period_of(policy.hz));
  sub.lockstep.store(policy.lockstep ? 1 : 0);
  sub.order.store(policy.order);
  sub.next_due_ns.store(s_->now()); // first tick at once
  sub.joined_phase.store(s_->hdr->release_phase.load(std::memory_order_seq_cst));
  sub.kind.store(kSubPeriodic, std::memory_order_release);
  Subscription out;
  out.shared_ = s_;
  out.slot_ = *slot;
  out.periodic_ = true;
  out.periodic_cfg_ = policy;
  if (policy.interrupt.valid()) {
    if (policy.interrupt.index >= s_->geo.capacity) {
      out.release();
      return Error{Errc::invalid_argument, "subscribe_periodic: bad interrupt handle"};
    }
    out.last_interrupt_ = s_->var(policy.interrupt.index).notify.load(std::memory_order_acquire);
  }
  return out;
}

Result<bool> Subscription::wait(Deadline deadline) {
  if (!shared_)
    return Error{Errc::invalid_argument, "wait on an empty subscription"};
  return periodic_ ? wait_tick(deadline) : wait_change(deadline);
}

Result<bool> Subscription::wait_change(Deadline deadline) {
  Shared &s = *shared_;
  VarSlot &v = s.var(var_);
  SubSlot &sub = s.sub(slot_);
  const std::int64_t dl = to_mono_ns(deadline);
  std::int64_t spin_until = 0;
  for (;;) {
    if (v.gen.load(std::memory_order_acquire) != var_gen_)
      return Error{Errc::removed, "subscription: variable was removed"};
    if (gone(s))
      return gone_error(s);
    std::uint32_t cur = v.notify.load(std::memory_order_acquire);
    if (cur != last_notify_) {
      if (change_.max_hz > 0) {
        // Rate limit: hold the wake until the next allowed instant, then hand over the latest.
        std::int64_t next = last_delivery_ns_ + std::int64_t(1e9 / change_.max_hz);
        std::int64_t now = mono_ns();
        if (now < next) {
          if (dl < next) {
            sleep_until_mono(dl);
            return false;
          }
          sleep_until_mono(next);
          cur = v.notify.load(std::memory_order_acquire);
        }
      }
      missed_ = std::uint32_t(cur - last_notify_) - 1;
      last_notify_ = cur;
      if (change_.trigger == Trigger::on_change) {
        std::uint64_t hsh = value_hash(s, var_, var_gen_);
        if (hsh == last_value_hash_)
          continue;
        last_value_hash_ = hsh;
      }
      last_delivery_ns_ = mono_ns();
      sub.delivered.fetch_add(1, std::memory_order_relaxed);
      return true;
    }
    WaitMode mode = change_.mode;
    if (mode == WaitMode::adaptive) {
      std::int64_t now = mono_ns();
      if (!spin_until)
        spin_until = now + std::int64_t(change_.spin_us) * 1000;
      mode = now < spin_until ? WaitMode::spin : WaitMode::block;
    }
    if (mode == WaitMode::spin) {
      if ((dl != INT64_MAX) && mono_ns() >= dl)
        return false;
      cpu_relax();
      continue;
    }
    // Counted before the re-check so a writer cannot slip between them (writer: notify++ then
    // waiters load; both seq_cst). A crash here over-counts, which only costs a futex_wake.
    v.waiters.fetch_add(1, std::memory_order_seq_cst);
    sub.waiting.store(1, std::memory_order_relaxed);
    bool timed_out = false;
    if (v.notify.load(std::memory_order_seq_cst) == last_notify_)
      timed_out = !futex_wait(v.notify, last_notify_, dl);
    sub.waiting.store(0, std::memory_order_relaxed);
    v.waiters.fetch_sub(1, std::memory_order_seq_cst);
    if (timed_out && v.notify.load(std::memory_order_acquire) == last_notify_)
      return false;
  }
}

bool Subscription::interrupt_changed() {
  if (!periodic_cfg_.interrupt.valid())
    return false;
  std::uint32_t n =
      shared_->var(periodic_cfg_.interrupt.index).notify.load(std::memory_order_acquire);
  if (n == last_interrupt_)
    return false;
  last_interrupt_ = n;
  interrupted_ = true;
  return true;
}

Result<bool> Subscription::wait_tick(Deadline deadline) {
  interrupted_ = false;
  Shared &s = *shared_;
  Header &h = *s.hdr;
  SubSlot &sub = s.sub(slot_);
  const std::int64_t dl = to_mono_ns(deadline);
  const std::uint64_t due = sub.next_due_ns.load(std::memory_order_acquire);
  const bool lockstep = sub.lockstep.load(std::memory_order_relaxed);
  const std::int32_t order = sub.order.load(std::memory_order_relaxed);
  if (h.clock_external) {
    for (;;) {
      if (gone(s))
        return gone_error(s);
      std::atomic<std::uint32_t> &word = lockstep ? sub.wake : h.clock_tick;
      std::uint32_t t = word.load(std::memory_order_seq_cst);
      std::uint64_t now = h.clock_now.load(std::memory_order_seq_cst);
      if (interrupt_changed())
        return true;
      if (now >= due && (!lockstep || (order <= h.release_order.load(std::memory_order_seq_cst) &&
                                       sub.joined_phase.load(std::memory_order_relaxed) !=
                                           h.release_phase.load(std::memory_order_seq_cst)))) {
        tick_ns_ = now;
        sub.delivered.fetch_add(1, std::memory_order_relaxed);
        return true;
      }
      if (periodic_cfg_.mode == WaitMode::spin) {
        if (dl != INT64_MAX && mono_ns() >= dl)
          return false;
        cpu_relax();
        continue;
      }
      if (!futex_wait(word, t, dl) && word.load() == t)
        return false;
    }
  }
  // Wall clock: the due time is a CLOCK_MONOTONIC instant; a timed sleep is the wait (on the
  // interrupt variable's futex word when there is one, so a write to it ends the sleep).
  // The thread's timer slack (50 us by default) would make every such wake up to that late: a
  // thread that waits for ticks asks for 1 ns, once.
  thread_local bool slack_set = false;
  if (!slack_set) {
    (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL); // best effort: lateness, not correctness
    slack_set = true;
  }
  // Step order on the wall clock: order k is due k x 2 ms after the period's tick (at most half a
  // period), so a reader steps after the writers of what it reads, as lockstep orders them (a
  // frame's percept then reaches Head in the tick it was made, not one period later).
  const std::int64_t stagger = std::min<std::int64_t>(std::int64_t(std::max(order, 0)) * kStaggerNs,
                                                      std::int64_t(sub.period_ns.load() / 2));
  std::int64_t due_mono = h.epoch_mono_ns + std::int64_t(due) + stagger;
  std::int64_t target = std::min(due_mono, dl);
  WaitMode mode = periodic_cfg_.mode;
  VarSlot *iv = periodic_cfg_.interrupt.valid() ? &s.var(periodic_cfg_.interrupt.index) : nullptr;
  if (mode == WaitMode::block) {
    if (iv) {
      while (mono_ns() < target) {
        if (gone(s))
          return gone_error(s);
        if (interrupt_changed())
          return true;
        iv->waiters.fetch_add(1, std::memory_order_seq_cst);
        if (iv->notify.load(std::memory_order_seq_cst) == last_interrupt_)
          futex_wait(iv->notify, last_interrupt_, target);
        iv->waiters.fetch_sub(1, std::memory_order_seq_cst);
      }
    } else {
      // On the clock word, not clock_nanosleep: on the wall clock only a shutdown or fbd's
      // death moves it, and either must end this wait.
      for (;;) {
        if (gone(s))
          return gone_error(s);
        std::uint32_t t = h.clock_tick.load(std::memory_order_seq_cst);
        if (gone(s))
          return gone_error(s);
        if (!futex_wait(h.clock_tick, t, target))
          break;
      }
    }
  } else {
    if (mode == WaitMode::adaptive)
      sleep_until_mono(target - std::int64_t(periodic_cfg_.spin_us) * 1000);
    while (mono_ns() < target)
      if (interrupt_changed() || gone(s))
        break;
      else
        cpu_relax();
  }
  if (gone(s))
    return gone_error(s);
  if (interrupt_changed())
    return true;
  if (mono_ns() < due_mono)
    return false;
  tick_ns_ = due + std::uint64_t(stagger);
  sub.delivered.fetch_add(1, std::memory_order_relaxed);
  return true;
}

void Subscription::ack() {
  if (!shared_ || !periodic_)
    return;
  Shared &s = *shared_;
  SubSlot &sub = s.sub(slot_);
  std::uint64_t period = sub.period_ns.load();
  std::uint64_t next = sub.next_due_ns.load() + period;
  std::uint64_t now = s.now();
  if (next <= now) { // overran: skip the ticks already past instead of bursting through them
    std::uint64_t skip = (now - next) / period + 1;
    next += skip * period;
    missed_ += skip;
  }
  sub.next_due_ns.store(next, std::memory_order_seq_cst);
  if (s.hdr->clock_external) {
    s.hdr->ack.fetch_add(1, std::memory_order_seq_cst);
    futex_wake(s.hdr->ack);
  }
}

void Subscription::set_hz(double hz) {
  if (!shared_ || !periodic_ || !(hz > 0))
    return;
  SubSlot &sub = shared_->sub(slot_);
  std::uint64_t old = sub.period_ns.load();
  std::uint64_t p = period_of(hz);
  sub.period_ns.store(p);
  // Re-aim the pending tick: last tick + new period.
  std::uint64_t due = sub.next_due_ns.load();
  if (due >= old)
    sub.next_due_ns.store(due - old + p);
  periodic_cfg_.hz = hz;
}

// --- the clock driver --------------------------------------------------------------------------

// A live slot of a lockstep periodic subscription: what the clock driver waits for and wakes.
static bool lockstep_periodic(const SubSlot &sub) {
  return sub.owner.load(std::memory_order_acquire) &&
         sub.kind.load(std::memory_order_acquire) == kSubPeriodic && sub.lockstep.load();
}

// skip_joined: leave out subscribers made during the current release (they step at the next one).
static bool pending(const Shared &s, std::uint64_t t, std::int32_t max_order,
                    std::int32_t *min_order, std::uint32_t *who, bool skip_joined = false) {
  bool any = false;
  if (min_order)
    *min_order = INT32_MAX;
  // Components activated but not yet subscribed: wait for them, they are due now.
  const CompSlot *comps = s.comps();
  for (int i = 0; i < 64; ++i) {
    const CompSlot &c = comps[i];
    if (!std::atomic_ref<std::uint32_t>(const_cast<std::uint32_t &>(c.used))
             .load(std::memory_order_acquire))
      continue;
    // Active but not ticking yet. (Deactivating components are not waited for: see the notes of
    // issue [followball]; it wedged a run once and the cause is not found yet.)
    std::uint32_t st = c.state.load(std::memory_order_seq_cst);
    if (st != 2 /* active */ || c.ticking.load(std::memory_order_seq_cst))
      continue;
    if (slot_dead(s, c.proc_slot) || s.proc(c.proc_slot).pid.load() != c.pid)
      continue;
    if (c.order > max_order)
      continue;
    any = true;
    if (who)
      *who = std::uint32_t(c.proc_slot);
    if (min_order)
      *min_order = std::min(*min_order, std::int32_t(c.order));
  }
  for (std::uint32_t i = 0; i < kMaxSubs; ++i) {
    const SubSlot &sub = s.sub(i);
    if (!lockstep_periodic(sub))
      continue;
    std::uint32_t owner = sub.owner.load(std::memory_order_acquire);
    if (sub.next_due_ns.load(std::memory_order_seq_cst) > t) // before the liveness syscall
      continue;
    if (slot_dead(s, int(owner) - 1))
      continue;
    if (skip_joined && sub.joined_phase.load(std::memory_order_seq_cst) ==
                           s.hdr->release_phase.load(std::memory_order_seq_cst))
      continue;
    std::int32_t o = sub.order.load();
    if (o > max_order)
      continue;
    any = true;
    if (who)
      *who = owner - 1;
    if (min_order)
      *min_order = std::min(*min_order, o);
  }
  return any;
}

namespace {
// A lockstep step is most often microseconds of work on the other core: the simulator spins that
// long for its ack before it sleeps, and so saves both a futex sleep and the wake-up of an idle
// core (tens of microseconds on a VM) on every tick.
constexpr std::int64_t kAckSpinNs = 40'000;

// Wakes the lockstep subscribers this round releases (due by t, order <= o), each on its word.
void wake_released(Shared &s, std::uint64_t t, std::int32_t o) {
  for (std::uint32_t i = 0; i < kMaxSubs; ++i) {
    SubSlot &sub = s.sub(i);
    if (!lockstep_periodic(sub) || sub.next_due_ns.load(std::memory_order_seq_cst) > t ||
        sub.order.load() > o)
      continue;
    sub.wake.fetch_add(1, std::memory_order_seq_cst);
    futex_wake(sub.wake);
  }
}

bool ack_wait(std::atomic<std::uint32_t> &word, std::uint32_t seen, std::int64_t deadline) {
  const std::int64_t spin_end = mono_ns() + kAckSpinNs;
  do {
    for (int i = 0; i < 64; ++i) {
      if (word.load(std::memory_order_seq_cst) != seen)
        return true;
      cpu_relax();
    }
  } while (mono_ns() < spin_end);
  return futex_wait(word, seen, deadline);
}
} // namespace

void detail::nudge_clock_waiters(Shared &s) {
  s.hdr->clock_tick.fetch_add(1, std::memory_order_seq_cst);
  futex_wake(s.hdr->clock_tick);
  for (std::uint32_t i = 0; i < kMaxSubs; ++i) {
    SubSlot &sub = s.sub(i);
    if (lockstep_periodic(sub)) {
      sub.wake.fetch_add(1, std::memory_order_seq_cst);
      futex_wake(sub.wake);
    }
  }
}

Status Blackboard::step_clock_to(std::uint64_t t, Deadline deadline) {
  Header &h = *s_->hdr;
  if (!h.clock_external)
    return {Errc::invalid_argument, "step_clock_to: blackboard '" + s_->bb_name +
                                        "' runs on the wall clock "
                                        "(start fbd with --clock external)"};
  std::uint64_t now = h.clock_now.load();
  if (t < now)
    return {Errc::invalid_argument, "step_clock_to(" + std::to_string(t) + "): the clock is at " +
                                        std::to_string(now) + " and never goes back"};
  if (gone(*s_))
    return gone_error(*s_);
  const std::int64_t dl = to_mono_ns(deadline);
  // Between steps nothing lockstep may run (release_order stays at INT32_MIN), so a subscriber
  // that joins late takes its first step at the next step_clock_to, in order, like the others.
  h.release_order.store(INT32_MIN, std::memory_order_seq_cst);
  h.release_phase.fetch_add(1, std::memory_order_seq_cst); // everyone made before now may step
  h.clock_now.store(t, std::memory_order_seq_cst);
  h.clock_tick.fetch_add(1, std::memory_order_seq_cst);
  futex_wake(h.clock_tick); // free-running (non-lockstep) periodic subscribers
  Status result;
  for (;;) {
    std::int32_t o;
    if (!pending(*s_, t, INT32_MAX, &o, nullptr))
      break;
    h.release_phase.fetch_add(1, std::memory_order_seq_cst);
    h.release_order.store(o, std::memory_order_seq_cst);
    wake_released(*s_, t, o);
    bool timed_out = false;
    for (;;) {
      std::uint32_t a = h.ack.load(std::memory_order_seq_cst);
      std::uint32_t who = 0;
      if (gone(*s_)) {
        h.release_order.store(INT32_MIN, std::memory_order_seq_cst);
        return gone_error(*s_);
      }
      if (!pending(*s_, t, o, nullptr, &who, /*skip_joined=*/true))
        break;
      if (!ack_wait(h.ack, a, dl) && h.ack.load() == a) {
        ProcSlot &p = s_->proc(int(who));
        result = {Errc::timeout, "step_clock_to: process '" +
                                     std::string(p.name, strnlen(p.name, sizeof p.name)) +
                                     "' (pid " + std::to_string(p.pid.load()) +
                                     ") did not ack its tick at t=" + std::to_string(t) + " ns"};
        timed_out = true;
        break;
      }
    }
    if (timed_out)
      break;
  }
  h.release_order.store(INT32_MIN, std::memory_order_seq_cst);
  return result;
}

std::uint64_t Blackboard::next_due_ns() const {
  std::uint64_t best = UINT64_MAX;
  for (std::uint32_t i = 0; i < kMaxSubs; ++i) {
    const SubSlot &sub = s_->sub(i);
    if (!lockstep_periodic(sub))
      continue;
    if (slot_dead(*s_, int(sub.owner.load(std::memory_order_acquire)) - 1))
      continue;
    best = std::min(best, sub.next_due_ns.load());
  }
  return best;
}

Result<std::uint64_t> Blackboard::wait_for_change(std::string_view name, std::uint64_t after_seq,
                                                  Deadline deadline) const {
  auto h = find(name);
  if (!h)
    return h.error();
  const VarSlot &v = s_->var(h->index);
  const std::int64_t dl = to_mono_ns(deadline);
  VarSlot &mv = const_cast<VarSlot &>(v);
  for (;;) {
    std::uint32_t n = v.notify.load(std::memory_order_seq_cst);
    if (v.gen.load() != h->gen)
      return Error{Errc::removed, "'" + std::string(name) + "' was removed"};
    std::uint64_t seq = ctrl_seq(effective_ctrl(*s_, h->index));
    if (seq > after_seq)
      return seq;
    if (gone(*s_))
      return gone_error(*s_);
    mv.waiters.fetch_add(1, std::memory_order_seq_cst);
    bool ok = true;
    if (mv.notify.load(std::memory_order_seq_cst) == n)
      ok = futex_wait(mv.notify, n, dl);
    mv.waiters.fetch_sub(1, std::memory_order_seq_cst);
    if (!ok && mv.notify.load() == n)
      return Error{Errc::timeout, "wait_for_change('" + std::string(name) + "'): still at seq " +
                                      std::to_string(seq) + " at the deadline"};
  }
}

} // namespace fb
