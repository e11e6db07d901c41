// The runtime's loops: wait for the registry's state, on_activate, step at the frequency (or
// the lockstep tick) until deactivated, on_deactivate; a callback that throws is contained.
#include "runtime.hpp"

#include "fb/logging.hpp"

#include <cmath>
#include <cstdio>

#include "stats.hpp"

namespace fb {

int Runtime::loop(Blackboard &bb, Component &c, const Contract &k, const RunOptions &o,
                  Stats &stats, std::atomic<bool> &stop) {
  const std::string &n = k.name;
  auto state_h = bb.find(n + "/state"), freq_h = bb.find(n + "/freq");
  if (!state_h || !freq_h)
    return kGone;
  while (!stop) {
    auto cur = bb.read(*state_h);
    if (!cur)
      return cur.code() == Errc::no_daemon ? kGone : kRefused;
    auto info = component(bb, n);
    if (!info)
      return info.code() == Errc::no_daemon ? kGone : kOk;
    if (info->state == ComponentState::active) {
      Status refusal;
      if (int rc = guarded(bb, k, "on_activate", [&] { refusal = c.on_activate(); }); rc >= 0) {
        if (rc)
          return rc;
        continue;
      }
      if (!refusal) { // the component said no: the activation fails with its message
        log::warn("refused the activation: {}", refusal.message());
        // fbd gone: the next wait says so (exit 4)
        (void)refuse_activation(bb, n, refusal.message());
        continue;
      }
      stats.reset();
      log::info("active");
      int rc = active(bb, c, k, o, *state_h, *freq_h, stats, stop);
      log::info("inactive");
      bb.heartbeat(0); // not stepping: not watched
      int rd = guarded(bb, k, "on_deactivate", [&] { c.on_deactivate(); });
      (void)finish_deactivation(bb, n); // fbd gone: the next wait says so (exit 4)
      if (rc)
        return rc;
      if (rd > 0)
        return rd;
      continue;
    }
    if (info->state == ComponentState::deactivating) { // activated and dropped before we ran
      (void)finish_deactivation(bb, n);                // fbd gone: the next wait says so (exit 4)
      continue;
    }
    if (info->state != ComponentState::inactive && info->state != ComponentState::error)
      return kOk; // unregistered: exit
    auto w = bb.wait_for_change(n + "/state", cur->seq, kForever);
    if (!w && w.code() != Errc::timeout)
      return w.code() == Errc::no_daemon ? kGone : kRefused;
  }
  return kOk;
}

// A callback that throws must not take the process down with the actuator still held: its
// actuators go to their safe values, the message to Name/error, and the component stays
// available: in state error after a step(), inactive (the activation refused) otherwise.
// Returns -1 when fn returned normally, else the exit status (kGone if fbd went away, which is
// what makes most calls fail), kOk to go on.
template <class F>
int Runtime::guarded(Blackboard &bb, const Contract &k, const char *what, F &&fn) {
  std::string why;
  try {
    fn();
    return -1;
  } catch (const std::exception &e) {
    why = e.what();
  } catch (...) {
    why = "an exception that is not a std::exception";
  }
  if (!bb.alive())
    return kGone;
  log::error("{}() threw: {}", what, why);
  std::string msg = std::string(what) + "() threw: " + why;
  if (std::string_view(what) == "step")
    (void)fail_component(bb, k.name, msg); // fbd gone: the loop exits 4 next
  else
    (void)refuse_activation(bb, k.name, msg); // fbd gone: the loop exits 4 next
  return kOk;
}

std::uint32_t Runtime::heartbeat_ms(const RunOptions &o, double hz) {
  if (o.heartbeat_ms > 0)
    return std::uint32_t(std::llround(o.heartbeat_ms));
  return std::uint32_t(std::llround(3000.0 / hz + 100.0));
}

int Runtime::active(Blackboard &bb, Component &c, const Contract &k, const RunOptions &o,
                    Handle state_h, Handle freq_h, Stats &stats, std::atomic<bool> &stop) {
  auto f0 = bb.read_as<double>(freq_h);
  if (!f0)
    return f0.code() == Errc::no_daemon ? kGone : kRefused;
  double hz = f0->value > 0 ? f0->value : k.freq_hz;
  Periodic p{hz,     bb.clock_mode() == ClockMode::external, step_order(bb, k), WaitMode::block, 50,
             state_h};
  auto sub = bb.subscribe_periodic(p);
  if (!sub) {
    // Refused, not exited: the activation fails with this message and we stay available.
    if (sub.code() == Errc::no_daemon)
      return kGone;
    log::error("cannot step: {}", sub.message());
    (void)refuse_activation(bb, k.name, sub.message()); // fbd gone: the loop exits 4 next
    return kOk;
  }
  (void)set_ticking(bb, k.name, true); // fbd gone: the first wait says so
  struct Untick {                      // however active() ends, it is not ticking any more
    Blackboard &bb;
    const std::string &n;
    ~Untick() { (void)set_ticking(bb, n, false); } // fbd gone: nothing to tell
  } untick{bb, k.name};
  bb.heartbeat(heartbeat_ms(o, hz));
  // The registry (under the segment lock) is asked only when Name/state moved: every change of
  // it since subscribe_periodic() interrupts the wait, so the step path stays lock-free.
  bool check = true;
  while (!stop) {
    if (check) {
      auto info = component(bb, k.name);
      if (!info)
        return info.code() == Errc::no_daemon ? kGone : kOk;
      if (info->state != ComponentState::active)
        return kOk;
      check = false;
    }
    auto r = sub->wait(kForever);
    if (!r)
      return r.code() == Errc::no_daemon ? kGone : kRefused;
    if (sub->interrupted()) {
      check = true; // the state moved: look again
      continue;
    }
    if (!*r)
      continue;
    auto f = bb.read_as<double>(freq_h);
    if (f && f->value > 0 && f->value != hz) { // a new Name/freq takes effect from this step on
      hz = f->value;
      sub->set_hz(hz);
    }
    std::uint64_t start = bb.now_ns();
    std::int64_t t0 = mono_ns();
    if (int rc = guarded(bb, k, "step", [&] { c.step(); }); rc >= 0)
      return rc;
    std::int64_t t1 = mono_ns();
    ++c.steps_;
    sub->ack();
    stats.record(start, t0, double(t1 - t0) / 1000.0, 1.0 / hz, c.steps_, c.write_errors_);
    bb.heartbeat(heartbeat_ms(o, hz));
  }
  return kOk;
}

} // namespace fb
