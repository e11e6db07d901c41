// The activation tree's registry (component and actuator slots of the segment), shared by
// activation.cpp (activate, deactivate, modulate: what holders do) and registration.cpp
// (register, actuators, process death and hangs: what components and fbd do). Every member is
// used with the segment's meta_lock held.
#pragma once

#include "fb/usage.hpp"

#include <cmath>
#include <cstring>
#include <string>
#include <string_view>

#include "fb/activation.hpp"
#include "shared.hpp"
#include "var_access.hpp"

namespace fb::registry {
using namespace fb::detail;

inline std::string str(const char *c, std::size_t n) {
  return std::string(c, strnlen(c, n));
}
template <std::size_t N> inline void put(char (&dst)[N], std::string_view s) {
  std::memset(dst, 0, N);
  std::memcpy(dst, s.data(), std::min(s.size(), N - 1));
}

struct Registry {
  Shared &s;
  Blackboard &bb;
  CompSlot *comps() { return s.comps(); }
  ActSlot *acts() { return s.acts(); }
  int find(std::string_view name) {
    for (int i = 0; i < kMaxComponents; ++i)
      if (comps()[i].used && str(comps()[i].name, sizeof comps()[i].name) == name)
        return i;
    return -1;
  }
  CompSlot &c(int i) { return comps()[i]; }
  std::string name(int i) { return str(c(i).name, sizeof c(i).name); }
  ComponentState state(int i) { return ComponentState(c(i).state.load()); }
  bool process_alive(int i) {
    return c(i).proc_slot >= 0 && !slot_dead(s, c(i).proc_slot) &&
           s.proc(c(i).proc_slot).pid.load() == c(i).pid;
  }
  // Mirrors the state into Name/state (written under the lock, so in order), which also wakes
  // the component's runtime.
  void set_state(int i, ComponentState st) {
    c(i).state.store(std::uint32_t(st));
    Handle h{c(i).state_var, c(i).state_gen};
    (void)bb.write(h, std::string_view(state_name(st)));
    if (s.hdr->clock_external) // a lockstep wait sleeps on the clock: nudge it
      nudge_clock_waiters(s);
    // An activate() waiting for the component to start (or to refuse, or die) sleeps on ack.
    s.hdr->ack.fetch_add(1, std::memory_order_seq_cst);
    futex_wake(s.hdr->ack);
  }
  static std::int32_t holder_of(ActSlot &a) {
    return std::atomic_ref<std::int32_t>(a.holder).load(std::memory_order_acquire);
  }
  static void set_holder(ActSlot &a, std::int32_t h) {
    std::atomic_ref<std::int32_t>(a.holder).store(h, std::memory_order_release);
  }
  // The safe values go out before the hold ends, so no other writer can slip in between and
  // have its command overwritten by them.
  void write_safe(ActSlot &a) {
    g_force_write = true;
    for (std::uint32_t k = 0; k < a.n_cmd && k < std::uint32_t(kMaxCommandsPerActuator); ++k) {
      const ActCmd &cmd = a.cmd[k];
      Handle h{cmd.var, cmd.gen};
      switch (Type(cmd.type)) {
      case Type::boolean:
        (void)bb.write(h, cmd.safe[0] != 0);
        break;
      case Type::int64:
        (void)bb.write(h, std::int64_t(cmd.safe[0]));
        break;
      case Type::vector:
        (void)bb.write(h, std::span<const double>(
                              cmd.safe, std::min<std::uint32_t>(cmd.len, kMaxSafeVectorLen)));
        break;
      default:
        (void)bb.write(h, cmd.safe[0]);
      }
    }
    g_force_write = false;
  }
  void release_actuators(int i) {
    for (int a = 0; a < kMaxActuators; ++a) {
      if (acts()[a].suspended == i + 1)
        acts()[a].suspended = 0;
      if (holder_of(acts()[a]) != i + 1)
        continue;
      write_safe(acts()[a]);
      set_holder(acts()[a], 0);
    }
  }
  int holders(int i) {
    int n = 0;
    for (auto &h : c(i).holders)
      n += h.kind != kHolderNone;
    return n;
  }
  // i has lost its last holder: it goes (deactivating if its process will acknowledge), and so
  // does everything only it held.
  void drop(int i) {
    if (state(i) != ComponentState::active)
      return;
    if (process_alive(i)) {
      // The safe values go out now, from the deactivating process, not when the component's
      // on_deactivate() gets to run: in lockstep that instant depends on scheduling, and a
      // backend reading the commands in between would make the run depend on machine load.
      for (int a = 0; a < kMaxActuators; ++a)
        if (holder_of(acts()[a]) == i + 1)
          write_safe(acts()[a]);
      set_state(i, ComponentState::deactivating);
    } else {
      release_actuators(i);
      set_state(i, ComponentState::inactive);
    }
    release_children_of(i);
  }
  void release_children_of(int parent) {
    std::string pn = name(parent);
    for (int k = 0; k < kMaxComponents; ++k) {
      if (!c(k).used || k == parent)
        continue;
      bool had = false;
      for (auto &h : c(k).holders)
        if (h.kind == kHolderComponent && str(h.name, sizeof h.name) == pn) {
          h.kind = kHolderNone;
          had = true;
        }
      if (had && holders(k) == 0)
        drop(k);
    }
  }
  // Calls f(i) for each component slot registered by the process (proc_slot, pid).
  template <class F> void for_each_of(int proc_slot, std::int32_t pid, F &&f) {
    for (int i = 0; i < kMaxComponents; ++i)
      if (c(i).used && c(i).proc_slot == proc_slot && c(i).pid == pid)
        f(i);
  }
  int actuator(std::string_view a, bool create) {
    for (int k = 0; k < kMaxActuators; ++k)
      if (acts()[k].used && str(acts()[k].name, sizeof acts()[k].name) == a)
        return k;
    if (!create)
      return -1;
    for (int k = 0; k < kMaxActuators; ++k)
      if (!acts()[k].used) {
        acts()[k].used = 1;
        put(acts()[k].name, a);
        set_holder(acts()[k], 0);
        acts()[k].suspended = 0;
        acts()[k].n_cmd = 0;
        return k;
      }
    return -1;
  }
};

inline Status check_settings(Registry &r, int i, const Settings &st) {
  std::string cn = r.name(i);
  if (st.freq_hz != 0 && !(st.freq_hz > 0 && st.freq_hz <= kMaxFreqHz))
    return {Errc::invalid_argument, "freq for '" + cn + "': " + std::to_string(st.freq_hz) +
                                        " Hz is out of range (0, " + to_string(Value{kMaxFreqHz}) +
                                        "]"};
  for (auto &[p, v] : st.params) {
    const ParamRec *spec = nullptr;
    for (std::uint32_t k = 0; k < r.c(i).n_params; ++k)
      if (str(r.c(i).params[k].name, sizeof r.c(i).params[k].name) == p)
        spec = &r.c(i).params[k];
    if (!spec) {
      std::string known;
      for (std::uint32_t k = 0; k < r.c(i).n_params; ++k)
        known += (k ? ", " : "") + str(r.c(i).params[k].name, sizeof r.c(i).params[k].name);
      std::vector<std::string> names;
      for (std::uint32_t k = 0; k < r.c(i).n_params; ++k)
        names.push_back(str(r.c(i).params[k].name, sizeof r.c(i).params[k].name));
      std::string hint = did_you_mean(p, names);
      return {Errc::not_found, "component '" + cn + "' has no parameter '" + p + "'" +
                                   (known.empty() ? " (it has none)" : " (it has: " + known + ")") +
                                   hint};
    }
    Type t = Type(spec->type);
    double x;
    if (auto *d = std::get_if<double>(&v)) {
      if (t == Type::boolean || (t == Type::int64 && *d != std::floor(*d)))
        return {Errc::type_mismatch,
                "parameter " + cn + "/" + p + " is " + type_name(t) + ", not double"};
      x = *d;
    } else if (auto *n = std::get_if<std::int64_t>(&v)) {
      if (t == Type::boolean)
        return {Errc::type_mismatch, "parameter " + cn + "/" + p + " is bool, not int"};
      x = double(*n);
    } else if (auto *b = std::get_if<bool>(&v)) {
      if (t != Type::boolean)
        return {Errc::type_mismatch,
                "parameter " + cn + "/" + p + " is " + type_name(t) + ", not bool"};
      x = *b ? 1 : 0;
    } else {
      return {Errc::type_mismatch, "parameter " + cn + "/" + p + " takes a number or a bool"};
    }
    if (!std::isfinite(x) ||
        ((spec->min != 0 || spec->max != 0) && (x < spec->min || x > spec->max)))
      return {Errc::invalid_argument, "parameter " + cn + "/" + p + " = " + to_string(v) +
                                          " is out of range [" + to_string(Value{spec->min}) +
                                          ", " + to_string(Value{spec->max}) + "]"};
  }
  return {};
}

inline void apply_settings(Registry &r, int i, const Settings &st) {
  CompSlot &c = r.c(i);
  if (st.freq_hz != 0)
    (void)r.bb.write(Handle{c.freq_var, c.freq_gen}, st.freq_hz);
  for (auto &[p, v] : st.params)
    for (std::uint32_t k = 0; k < c.n_params; ++k) {
      ParamRec &pr = c.params[k];
      if (str(pr.name, sizeof pr.name) != p)
        continue;
      Handle h{pr.var, pr.gen};
      Type t = Type(pr.type);
      double x = std::holds_alternative<double>(v)         ? std::get<double>(v)
                 : std::holds_alternative<std::int64_t>(v) ? double(std::get<std::int64_t>(v))
                                                           : (std::get<bool>(v) ? 1.0 : 0.0);
      if (t == Type::boolean)
        (void)r.bb.write(h, x != 0);
      else if (t == Type::int64)
        (void)r.bb.write(h, std::int64_t(std::llround(x)));
      else
        (void)r.bb.write(h, x);
    }
}

inline ComponentInfo info_of(Registry &r, int i) {
  ComponentInfo ci;
  CompSlot &c = r.c(i);
  ci.name = r.name(i);
  ci.state = r.state(i);
  ci.alive = r.process_alive(i); // false before fbd has recorded a crash, too
  ci.hung = ci.alive && r.s.proc(c.proc_slot).hung.load() != 0;
  ci.pid = c.pid;
  auto f = r.bb.read_as<double>(Handle{c.freq_var, c.freq_gen});
  ci.freq_hz = f ? f->value : 0;
  for (std::uint32_t a = 0; a < c.n_act; ++a)
    ci.actuators.push_back(str(c.act[a], sizeof c.act[a]));
  for (auto &h : c.holders)
    if (h.kind != kHolderNone)
      ci.holders.push_back({str(h.name, sizeof h.name), h.kind == kHolderComponent});
  for (auto &h : c.previous)
    if (h.kind != kHolderNone)
      ci.previous.push_back({str(h.name, sizeof h.name), h.kind == kHolderComponent});
  for (std::uint32_t k = 0; k < c.n_params; ++k) {
    ParamRec &p = c.params[k];
    ci.params.push_back({str(p.name, sizeof p.name), Type(p.type), p.def, p.min, p.max, {}});
  }
  ci.activations = c.activations;
  return ci;
}

// Names the nearest registered component when there is one near (a typo), else asks whether
// its process runs. Called under the meta lock, as every caller holds it.
inline Status not_registered(const Shared &s, std::string_view n) {
  std::vector<std::string> names;
  CompSlot *cs = const_cast<Shared &>(s).comps();
  for (int i = 0; i < kMaxComponents; ++i)
    if (cs[i].used)
      names.push_back(str(cs[i].name, sizeof cs[i].name));
  std::string hint = did_you_mean(n, names);
  return {Errc::not_found, "unknown component '" + std::string(n) + "' on blackboard '" +
                               s.bb_name + "'" +
                               (hint.empty() ? " (is its process running?)" : hint)};
}

} // namespace fb::registry
