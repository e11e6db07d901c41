// What holders do to the activation tree: activate (with the wait for a deactivating holder
// of an actuator), deactivate, release, modulate, and the registry's read side.
#include "fb/activation.hpp"

#include <thread>

#include "registry.hpp"

namespace fb {
using namespace detail;
using namespace registry;

const char *state_name(ComponentState s) {
  switch (s) {
  case ComponentState::not_running:
    return "not_running";
  case ComponentState::inactive:
    return "inactive";
  case ComponentState::active:
    return "active";
  case ComponentState::deactivating:
    return "deactivating";
  case ComponentState::crashed:
    return "crashed";
  case ComponentState::error:
    return "error";
  }
  return "?";
}

namespace {
// After a grant: the component's process must start stepping (ticking), refuse (state back to
// inactive, Name/error written) or die. A frozen process is reported, not waited for forever.
Status await_start(Blackboard &bb, std::string_view child, const std::string &err_var,
                   std::uint64_t err_seq) {
  Shared &s = Access::shared(bb);
  const std::int64_t give_up = mono_ns() + 1'000'000'000;
  for (;;) {
    std::uint32_t a = s.hdr->ack.load(std::memory_order_seq_cst);
    ComponentState st;
    bool alive, ticking;
    {
      if (gone(s))
        return gone_error(s);
      LockGuard g(s.hdr->meta_lock);
      Registry r{s, bb};
      int i = r.find(child);
      if (i < 0)
        return not_registered(s, child);
      st = r.state(i);
      alive = r.process_alive(i);
      ticking = r.c(i).ticking.load() != 0;
    }
    if (st == ComponentState::active && ticking)
      return {};
    std::string why;
    if (auto e = bb.get(err_var); e && e->seq > err_seq)
      why = std::get<std::string>(e->value);
    const std::string n(child);
    if (!why.empty())
      return {Errc::refused, "component '" + n + "' refused the activation: " + why};
    if (!alive || st == ComponentState::crashed)
      return {Errc::refused, "component '" + n + "' died while being activated"};
    if (st == ComponentState::not_running)
      return {Errc::refused, "component '" + n + "' exited while being activated"};
    if (st != ComponentState::active)
      return {}; // someone deactivated it meanwhile
    std::int64_t now = mono_ns();
    if (now >= give_up)
      return {Errc::timeout, "component '" + std::string(child) +
                                 "' was activated but has not started stepping within 1 s "
                                 "(frozen? see fbctl ps)"};
    futex_wait(s.hdr->ack, a, std::min(give_up, now + 50'000'000));
  }
}
} // namespace

namespace {

// Every actuator of i is free or already i's; one held by a component on its way down names that
// component in wait_on (try again when it is down); one held by an active component refuses.
Status actuators_free(Registry &r, int i, std::string_view child, std::string &wait_on) {
  for (std::uint32_t a = 0; a < r.c(i).n_act && wait_on.empty(); ++a) {
    int k = r.actuator(str(r.c(i).act[a], sizeof r.c(i).act[a]), false);
    int h = k < 0 ? 0 : Registry::holder_of(r.acts()[k]);
    if (h == 0 || h == i + 1)
      continue;
    int hi = h - 1;
    if (r.state(hi) == ComponentState::deactivating && r.process_alive(hi)) {
      wait_on = r.name(hi);
      continue;
    }
    std::string by;
    for (auto &hh : r.c(hi).holders)
      if (hh.kind != kHolderNone)
        by += (by.empty() ? "" : ", ") + str(hh.name, sizeof hh.name);
    return {Errc::refused, "cannot activate '" + std::string(child) + "': actuator '" +
                               str(r.c(i).act[a], sizeof r.c(i).act[a]) + "' is held by '" +
                               r.name(hi) + "' (" + state_name(r.state(hi)) +
                               (by.empty() ? "" : ", activated by " + by) + ")"};
  }
  return {};
}

// The grant: requester becomes a holder (unless it is one), i takes its actuators, the settings
// apply. granted: i goes from inactive to active (the caller then waits for it to start).
Status grant(Registry &r, int i, std::string_view child, std::string_view requester,
             bool operator_hold, bool held, const Settings &st, bool &granted) {
  if (!held) {
    int free_h = -1;
    for (int k = 0; k < kMaxHolders && free_h < 0; ++k)
      if (r.c(i).holders[k].kind == kHolderNone)
        free_h = k;
    if (free_h < 0)
      return {Errc::full, "component '" + std::string(child) + "' already has " +
                              std::to_string(kMaxHolders) + " holders"};
    r.c(i).holders[free_h].kind = operator_hold ? kHolderOperator : kHolderComponent;
    put(r.c(i).holders[free_h].name, requester);
  }
  for (std::uint32_t a = 0; a < r.c(i).n_act; ++a) {
    int k = r.actuator(str(r.c(i).act[a], sizeof r.c(i).act[a]), true);
    if (k >= 0) {
      Registry::set_holder(r.acts()[k], i + 1);
      r.acts()[k].suspended = 0;
    }
  }
  apply_settings(r, i, st);
  if (r.state(i) == ComponentState::active)
    return {};
  r.c(i).activations++;
  granted = true;
  r.set_state(i, ComponentState::active);
  return {};
}

// Under the lock: grant, refuse, or name in wait_on a component to wait for first.
Status try_activate(Registry &r, std::string_view child, std::string_view requester,
                    bool operator_hold, const Settings &st, std::string &wait_on, bool &granted) {
  int i = r.find(child);
  if (i < 0)
    return not_registered(r.s, child);
  ComponentState cs = r.state(i);
  if (cs == ComponentState::not_running || cs == ComponentState::crashed || !r.process_alive(i))
    return {Errc::not_found,
            "component '" + std::string(child) + "' is " +
                (cs == ComponentState::crashed || !r.process_alive(i) ? "crashed" : "not running") +
                ": nothing to activate"};
  if (!operator_hold) {
    int p = r.find(requester);
    if (p < 0 || r.state(p) != ComponentState::active)
      return {Errc::invalid_argument, "activate '" + std::string(child) + "': requester '" +
                                          std::string(requester) + "' is not an active component"};
    if (p == i)
      return {Errc::cycle, "a component cannot activate itself"};
  }
  if (auto e = check_settings(r, i, st); !e)
    return e;
  bool held = false;
  for (auto &h : r.c(i).holders)
    held |= h.kind == (operator_hold ? kHolderOperator : kHolderComponent) &&
            str(h.name, sizeof h.name) == requester;
  if (cs == ComponentState::deactivating) {
    wait_on = std::string(child); // let it finish going down first
    return {};
  }
  if (held && cs == ComponentState::active) {
    apply_settings(r, i, st);
    return {};
  }
  if (auto e = actuators_free(r, i, child, wait_on); !e || !wait_on.empty())
    return e;
  return grant(r, i, child, requester, operator_hold, held, st, granted);
}

} // namespace

Status activate(Blackboard &bb, std::string_view child, std::string_view requester,
                bool operator_hold, const Settings &st, Deadline wait_release) {
  Shared &s = Access::shared(bb);
  if (gone(s))
    return gone_error(s);
  const std::string err_var = std::string(child) + "/error";
  std::uint64_t err_seq = 0;
  if (auto e = bb.get(err_var))
    err_seq = e->seq;
  for (;;) {
    std::string wait_on;
    bool granted = false;
    {
      LockGuard g(s.hdr->meta_lock);
      Registry r{s, bb};
      if (auto e = try_activate(r, child, requester, operator_hold, st, wait_on, granted); !e)
        return e;
    }
    if (granted)
      return await_start(bb, child, err_var, err_seq);
    if (wait_on.empty())
      return {}; // held already, or active: the settings applied
    // A component is on its way down: wait for its state to move, then try again.
    auto h = bb.find(wait_on + "/state");
    if (!h)
      return h.status();
    std::uint64_t seq = bb.read(*h)->seq;
    auto cur = component(bb, wait_on);
    if (cur && cur->state != ComponentState::deactivating)
      continue;
    auto w = bb.wait_for_change(wait_on + "/state", seq, wait_release);
    if (!w && w.code() == Errc::timeout)
      return {Errc::refused, "cannot activate '" + std::string(child) + "': '" + wait_on +
                                 "' is still deactivating (on_deactivate did not finish in time)"};
    if (!w)
      return w.status(); // fbd gone, variable removed: never spin on it
  }
}

Status deactivate(Blackboard &bb, std::string_view child, std::string_view requester,
                  bool operator_hold) {
  Shared &s = Access::shared(bb);
  if (gone(s))
    return gone_error(s);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int i = r.find(child);
  if (i < 0)
    return not_registered(s, child);
  bool had = false;
  for (auto &h : r.c(i).holders) {
    if (h.kind == kHolderNone)
      continue;
    if (operator_hold || (h.kind == kHolderComponent && str(h.name, sizeof h.name) == requester)) {
      h.kind = kHolderNone;
      had = true;
    }
  }
  if (!had) {
    if (operator_hold)
      return {}; // nothing held it: already off
    return {Errc::not_found,
            "'" + std::string(requester) + "' does not hold '" + std::string(child) + "'"};
  }
  if (r.holders(i) == 0)
    r.drop(i);
  return {};
}

Status release_hold(Blackboard &bb, std::string_view child, std::string_view requester) {
  Shared &s = Access::shared(bb);
  if (gone(s))
    return gone_error(s);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int i = r.find(child);
  if (i < 0)
    return not_registered(s, child);
  bool had = false;
  for (auto &h : r.c(i).holders)
    if (h.kind != kHolderNone && str(h.name, sizeof h.name) == requester) {
      h.kind = kHolderNone;
      had = true;
    }
  if (!had)
    return {Errc::not_found,
            "'" + std::string(requester) + "' does not hold '" + std::string(child) + "'"};
  if (r.holders(i) == 0)
    r.drop(i);
  return {};
}

Status operator_deactivate(Blackboard &bb, std::string_view child, std::string_view requester,
                           bool force) {
  if (force)
    return deactivate(bb, child, requester, true);
  auto c = component(bb, child);
  if (!c)
    return c.status();
  bool mine = false;
  std::string others;
  for (auto &h : c->holders)
    if (h.name == requester)
      mine = true;
    else
      others += (others.empty() ? "" : ", ") + h.name;
  if (!mine)
    return {Errc::refused,
            "'" + std::string(requester) + "' holds no activation of '" + std::string(child) + "'" +
                (others.empty()
                     ? " (it is not active)"
                     : " (held by: " + others + "; deactivate --force drops every hold)")};
  return release_hold(bb, child, requester);
}

Status operator_disconnect(Blackboard &bb, std::string_view dst, bool force) {
  if (!force) {
    std::string_view ns = dst.substr(0, dst.find('/'));
    if (auto c = component(bb, ns); c && c->state == ComponentState::active)
      return {Errc::refused, "'" + std::string(dst) + "' is in the namespace of '" +
                                 std::string(ns) +
                                 "', which is active: disconnecting changes it under a running "
                                 "component (disconnect --force does it anyway)"};
  }
  return bb.disconnect(dst);
}

Status modulate(Blackboard &bb, std::string_view child, const Settings &st) {
  Shared &s = Access::shared(bb);
  if (gone(s))
    return gone_error(s);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int i = r.find(child);
  if (i < 0)
    return not_registered(s, child);
  if (auto e = check_settings(r, i, st); !e)
    return e;
  apply_settings(r, i, st);
  return {};
}

Result<ComponentInfo> component(const Blackboard &cbb, std::string_view name) {
  Blackboard &bb = const_cast<Blackboard &>(cbb);
  Shared &s = Access::shared(bb);
  if (gone(s))
    return gone_error(s);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int i = r.find(name);
  if (i < 0)
    return not_registered(s, name).error();
  return info_of(r, i);
}

std::vector<ComponentInfo> components(const Blackboard &cbb) {
  Blackboard &bb = const_cast<Blackboard &>(cbb);
  Shared &s = Access::shared(bb);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  std::vector<ComponentInfo> out;
  for (int i = 0; i < kMaxComponents; ++i)
    if (r.c(i).used)
      out.push_back(info_of(r, i));
  return out;
}

} // namespace fb
