#include "fb/activation.hpp"

#include <cmath>
#include <cstring>
#include <thread>

#include "shared.hpp"
#include "var_access.hpp"

namespace fb {
using namespace detail;

const char *state_name(ComponentState s) {
  switch (s) {
  case ComponentState::not_running: return "not_running";
  case ComponentState::inactive: return "inactive";
  case ComponentState::active: return "active";
  case ComponentState::deactivating: return "deactivating";
  case ComponentState::crashed: return "crashed";
  }
  return "?";
}

namespace {

std::string str(const char *c, std::size_t n) { return std::string(c, strnlen(c, n)); }
template <std::size_t N> void put(char (&dst)[N], std::string_view s) {
  std::memset(dst, 0, N);
  std::memcpy(dst, s.data(), std::min(s.size(), N - 1));
}

struct Registry {
  Shared &s;
  Blackboard &bb;
  CompSlot *comps() { return reinterpret_cast<CompSlot *>(s.base + s.hdr->comps_off); }
  ActSlot *acts() { return reinterpret_cast<ActSlot *>(s.base + s.hdr->acts_off); }
  int find(std::string_view name) {
    for (int i = 0; i < kMaxComponents; ++i)
      if (comps()[i].used && str(comps()[i].name, sizeof comps()[i].name) == name) return i;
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
    if (s.hdr->clock_external) { // a lockstep wait sleeps on the clock: nudge it
      s.hdr->clock_tick.fetch_add(1);
      futex_wake(s.hdr->clock_tick);
    }
  }
  void release_actuators(int i) {
    for (int a = 0; a < kMaxActuators; ++a)
      if (acts()[a].holder == i + 1) acts()[a].holder = 0;
  }
  int holders(int i) {
    int n = 0;
    for (auto &h : c(i).holders) n += h.kind != 0;
    return n;
  }
  // i has lost its last holder: it goes (deactivating if its process will acknowledge), and so
  // does everything only it held.
  void drop(int i) {
    if (state(i) != ComponentState::active) return;
    if (process_alive(i)) {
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
      if (!c(k).used || k == parent) continue;
      bool had = false;
      for (auto &h : c(k).holders)
        if (h.kind == 1 && str(h.name, sizeof h.name) == pn) {
          h.kind = 0;
          had = true;
        }
      if (had && holders(k) == 0) drop(k);
    }
  }
  int actuator(std::string_view a, bool create) {
    for (int k = 0; k < kMaxActuators; ++k)
      if (acts()[k].used && str(acts()[k].name, sizeof acts()[k].name) == a) return k;
    if (!create) return -1;
    for (int k = 0; k < kMaxActuators; ++k)
      if (!acts()[k].used) {
        acts()[k].used = 1;
        put(acts()[k].name, a);
        acts()[k].holder = 0;
        return k;
      }
    return -1;
  }
};

Status check_settings(Registry &r, int i, const Settings &st) {
  std::string cn = r.name(i);
  if (st.freq_hz != 0 && !(st.freq_hz > 0 && st.freq_hz <= 1000))
    return {Errc::invalid_argument, "freq for '" + cn + "': " + std::to_string(st.freq_hz) +
                                        " Hz is out of range (0, 1000]"};
  for (auto &[p, v] : st.params) {
    const ParamRec *spec = nullptr;
    for (std::uint32_t k = 0; k < r.c(i).n_params; ++k)
      if (str(r.c(i).params[k].name, sizeof r.c(i).params[k].name) == p) spec = &r.c(i).params[k];
    if (!spec) {
      std::string known;
      for (std::uint32_t k = 0; k < r.c(i).n_params; ++k)
        known += (k ? ", " : "") + str(r.c(i).params[k].name, sizeof r.c(i).params[k].name);
      return {Errc::not_found, "component '" + cn + "' has no parameter '" + p + "'" +
                                   (known.empty() ? " (it has none)" : " (it has: " + known + ")")};
    }
    Type t = Type(spec->type);
    double x;
    if (auto *d = std::get_if<double>(&v)) {
      if (t == Type::boolean || (t == Type::int64 && *d != std::floor(*d)))
        return {Errc::type_mismatch, "parameter " + cn + "/" + p + " is " + type_name(t) +
                                         ", not double"};
      x = *d;
    } else if (auto *n = std::get_if<std::int64_t>(&v)) {
      if (t == Type::boolean)
        return {Errc::type_mismatch, "parameter " + cn + "/" + p + " is bool, not int"};
      x = double(*n);
    } else if (auto *b = std::get_if<bool>(&v)) {
      if (t != Type::boolean)
        return {Errc::type_mismatch, "parameter " + cn + "/" + p + " is " + type_name(t) +
                                         ", not bool"};
      x = *b ? 1 : 0;
    } else {
      return {Errc::type_mismatch, "parameter " + cn + "/" + p + " takes a number or a bool"};
    }
    if (!std::isfinite(x) || ((spec->min != 0 || spec->max != 0) && (x < spec->min || x > spec->max)))
      return {Errc::invalid_argument, "parameter " + cn + "/" + p + " = " + to_string(v) +
                                          " is out of range [" + to_string(Value{spec->min}) +
                                          ", " + to_string(Value{spec->max}) + "]"};
  }
  return {};
}

void apply_settings(Registry &r, int i, const Settings &st) {
  CompSlot &c = r.c(i);
  if (st.freq_hz != 0) (void)r.bb.write(Handle{c.freq_var, c.freq_gen}, st.freq_hz);
  for (auto &[p, v] : st.params)
    for (std::uint32_t k = 0; k < c.n_params; ++k) {
      ParamRec &pr = c.params[k];
      if (str(pr.name, sizeof pr.name) != p) continue;
      Handle h{pr.var, pr.gen};
      Type t = Type(pr.type);
      double x = std::holds_alternative<double>(v)         ? std::get<double>(v)
                 : std::holds_alternative<std::int64_t>(v) ? double(std::get<std::int64_t>(v))
                                                           : (std::get<bool>(v) ? 1.0 : 0.0);
      if (t == Type::boolean) (void)r.bb.write(h, x != 0);
      else if (t == Type::int64) (void)r.bb.write(h, std::int64_t(std::llround(x)));
      else (void)r.bb.write(h, x);
    }
}

ComponentInfo info_of(Registry &r, int i) {
  ComponentInfo ci;
  CompSlot &c = r.c(i);
  ci.name = r.name(i);
  ci.state = r.state(i);
  ci.alive = r.process_alive(i); // false before fbd has recorded a crash, too
  ci.pid = c.pid;
  auto f = r.bb.read_as<double>(Handle{c.freq_var, c.freq_gen});
  ci.freq_hz = f ? f->value : 0;
  for (std::uint32_t a = 0; a < c.n_act; ++a) ci.actuators.push_back(str(c.act[a], sizeof c.act[a]));
  for (auto &h : c.holders)
    if (h.kind) ci.holders.push_back({str(h.name, sizeof h.name), h.kind == 1});
  for (auto &h : c.previous)
    if (h.kind) ci.previous.push_back({str(h.name, sizeof h.name), h.kind == 1});
  for (std::uint32_t k = 0; k < c.n_params; ++k) {
    ParamRec &p = c.params[k];
    ci.params.push_back({str(p.name, sizeof p.name), Type(p.type), p.def, p.min, p.max, {}});
  }
  ci.activations = c.activations;
  return ci;
}

Status not_registered(const Shared &s, std::string_view n) {
  return {Errc::not_found, "unknown component '" + std::string(n) + "' on blackboard '" +
                               s.bb_name + "' (is its process running?)"};
}

} // namespace

Status register_component(Blackboard &bb, const Registration &reg) {
  Shared &s = Access::shared(bb);
  if (reg.name.empty() || reg.name.size() >= sizeof(CompSlot::name) ||
      reg.name.find('/') != std::string::npos || !validate_name(reg.name))
    return {Errc::invalid_argument, "bad component name '" + reg.name +
                                        "': expected 1-31 chars of [A-Za-z0-9_.-]"};
  if (reg.actuators.size() > std::size_t(kMaxActuatorsPerComponent))
    return {Errc::invalid_argument, "component '" + reg.name + "': at most " +
                                        std::to_string(kMaxActuatorsPerComponent) + " actuators"};
  if (reg.params.size() > std::size_t(kMaxParams))
    return {Errc::invalid_argument, "component '" + reg.name + "': at most " +
                                        std::to_string(kMaxParams) + " parameters"};
  // Variables first: declare takes the same lock.
  auto state_h = bb.declare(reg.name + "/state", Type::string);
  if (!state_h) return state_h.status();
  auto freq_h = bb.declare(reg.name + "/freq", Type::float64);
  if (!freq_h) return freq_h.status();
  if (bb.read(*freq_h)->seq == 0) (void)bb.write(*freq_h, reg.default_hz);
  std::vector<Handle> ph;
  for (auto &p : reg.params) {
    if (p.name.size() >= sizeof(ParamRec::name))
      return {Errc::invalid_argument, "parameter name '" + p.name + "' is too long"};
    auto h = bb.declare(reg.name + "/param/" + p.name, p.type);
    if (!h) return h.status();
    if (bb.read(*h)->seq == 0) (void)bb.write(*h, p.type == Type::boolean ? Value{p.def != 0}
                                                  : p.type == Type::int64
                                                      ? Value{std::int64_t(std::llround(p.def))}
                                                      : Value{p.def});
    ph.push_back(*h);
  }
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int i = r.find(reg.name);
  if (i >= 0) {
    ComponentState st = r.state(i);
    if (st != ComponentState::not_running && st != ComponentState::crashed && r.process_alive(i) &&
        r.c(i).pid != s.pid)
      return {Errc::exists, "component '" + reg.name + "' is already running (pid " +
                                std::to_string(r.c(i).pid) + ")"};
  } else {
    for (int k = 0; k < kMaxComponents && i < 0; ++k)
      if (!r.c(k).used) i = k;
    if (i < 0)
      return {Errc::full, "blackboard '" + s.bb_name + "': all " + std::to_string(kMaxComponents) +
                              " component slots are in use"};
    new (&r.c(i)) CompSlot{};
    put(r.c(i).name, reg.name);
  }
  CompSlot &c = r.c(i);
  for (std::size_t a = 0; a < reg.actuators.size(); ++a)
    if (r.actuator(reg.actuators[a], true) < 0)
      return {Errc::full, "no room for actuator '" + reg.actuators[a] + "'"};
  c.pid = s.pid;
  c.proc_slot = s.slot;
  c.default_hz = reg.default_hz;
  c.order = reg.order;
  c.ticking.store(0);
  c.n_act = std::uint32_t(reg.actuators.size());
  for (std::size_t a = 0; a < reg.actuators.size(); ++a) put(c.act[a], reg.actuators[a]);
  c.n_params = std::uint32_t(reg.params.size());
  for (std::size_t k = 0; k < reg.params.size(); ++k) {
    put(c.params[k].name, reg.params[k].name);
    c.params[k].type = std::uint32_t(reg.params[k].type);
    c.params[k].def = reg.params[k].def;
    c.params[k].min = reg.params[k].min;
    c.params[k].max = reg.params[k].max;
    c.params[k].var = ph[k].index;
    c.params[k].gen = ph[k].gen;
  }
  c.state_var = state_h->index;
  c.state_gen = state_h->gen;
  c.freq_var = freq_h->index;
  c.freq_gen = freq_h->gen;
  for (auto &h : c.holders) h.kind = 0;
  c.used = 1;
  r.set_state(i, ComponentState::inactive);
  return {};
}

Status finish_deactivation(Blackboard &bb, std::string_view name) {
  Shared &s = Access::shared(bb);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int i = r.find(name);
  if (i < 0) return not_registered(s, name);
  if (r.state(i) == ComponentState::deactivating) {
    r.release_actuators(i);
    r.set_state(i, ComponentState::inactive);
  }
  return {};
}

Status set_ticking(Blackboard &bb, std::string_view name, bool ticking) {
  Shared &s = Access::shared(bb);
  {
    LockGuard g(s.hdr->meta_lock);
    Registry r{s, bb};
    int i = r.find(name);
    if (i < 0) return not_registered(s, name);
    r.c(i).ticking.store(ticking ? 1 : 0, std::memory_order_seq_cst);
  }
  s.hdr->ack.fetch_add(1, std::memory_order_seq_cst); // a lockstep driver may be waiting on it
  futex_wake(s.hdr->ack);
  return {};
}

Status unregister_component(Blackboard &bb, std::string_view name) {
  Shared &s = Access::shared(bb);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int i = r.find(name);
  if (i < 0) return not_registered(s, name);
  for (auto &h : r.c(i).holders) h.kind = 0;
  r.release_actuators(i);
  r.release_children_of(i);
  r.set_state(i, ComponentState::not_running);
  return {};
}

Status activate(Blackboard &bb, std::string_view child, std::string_view requester,
                bool operator_hold, const Settings &st, Deadline wait_release) {
  Shared &s = Access::shared(bb);
  for (;;) {
    std::string wait_on;
    {
      LockGuard g(s.hdr->meta_lock);
      Registry r{s, bb};
      int i = r.find(child);
      if (i < 0) return not_registered(s, child);
      ComponentState cs = r.state(i);
      if (cs == ComponentState::not_running || cs == ComponentState::crashed || !r.process_alive(i))
        return {Errc::not_found, "component '" + std::string(child) + "' is " +
                                     (cs == ComponentState::crashed || !r.process_alive(i)
                                          ? "crashed"
                                          : "not running") +
                                     ": nothing to activate"};
      if (!operator_hold) {
        int p = r.find(requester);
        if (p < 0 || r.state(p) != ComponentState::active)
          return {Errc::invalid_argument, "activate '" + std::string(child) + "': requester '" +
                                              std::string(requester) +
                                              "' is not an active component"};
        if (p == i) return {Errc::cycle, "a component cannot activate itself"};
      }
      if (auto e = check_settings(r, i, st); !e) return e;
      bool held = false;
      for (auto &h : r.c(i).holders)
        held |= h.kind == (operator_hold ? 2u : 1u) && str(h.name, sizeof h.name) == requester;
      if (cs == ComponentState::deactivating) {
        wait_on = std::string(child); // let it finish going down first
      } else if (held && cs == ComponentState::active) {
        apply_settings(r, i, st);
        return {};
      } else {
        // Actuators: all free or already ours, or the activation changes nothing.
        for (std::uint32_t a = 0; a < r.c(i).n_act && wait_on.empty(); ++a) {
          int k = r.actuator(str(r.c(i).act[a], sizeof r.c(i).act[a]), false);
          int h = k < 0 ? 0 : r.acts()[k].holder;
          if (h == 0 || h == i + 1) continue;
          int hi = h - 1;
          if (r.state(hi) == ComponentState::deactivating && r.process_alive(hi)) {
            wait_on = r.name(hi);
            continue;
          }
          std::string by;
          for (auto &hh : r.c(hi).holders)
            if (hh.kind) by += (by.empty() ? "" : ", ") + str(hh.name, sizeof hh.name);
          return {Errc::refused, "cannot activate '" + std::string(child) + "': actuator '" +
                                     str(r.c(i).act[a], sizeof r.c(i).act[a]) + "' is held by '" +
                                     r.name(hi) + "' (" + state_name(r.state(hi)) +
                                     (by.empty() ? "" : ", activated by " + by) + ")"};
        }
        if (wait_on.empty()) {
          int free_h = -1;
          for (int k = 0; k < kMaxHolders; ++k)
            if (r.c(i).holders[k].kind == 0 && free_h < 0) free_h = k;
          if (!held) {
            if (free_h < 0)
              return {Errc::full, "component '" + std::string(child) + "' already has " +
                                      std::to_string(kMaxHolders) + " holders"};
            r.c(i).holders[free_h].kind = operator_hold ? 2 : 1;
            put(r.c(i).holders[free_h].name, requester);
          }
          for (std::uint32_t a = 0; a < r.c(i).n_act; ++a) {
            int k = r.actuator(str(r.c(i).act[a], sizeof r.c(i).act[a]), true);
            if (k >= 0) r.acts()[k].holder = i + 1;
          }
          apply_settings(r, i, st);
          if (cs != ComponentState::active) {
            r.c(i).activations++;
            r.set_state(i, ComponentState::active);
          }
          return {};
        }
      }
    }
    // A component is on its way down: wait for its state to move, then try again.
    auto h = bb.find(wait_on + "/state");
    if (!h) return h.status();
    std::uint64_t seq = bb.read(*h)->seq;
    auto cur = component(bb, wait_on);
    if (cur && cur->state != ComponentState::deactivating) continue;
    auto w = bb.wait_for_change(wait_on + "/state", seq, wait_release);
    if (!w && w.code() == Errc::timeout)
      return {Errc::refused, "cannot activate '" + std::string(child) + "': '" + wait_on +
                                 "' is still deactivating (on_deactivate did not finish in time)"};
    if (!w) return w.status(); // fbd gone, variable removed: never spin on it
  }
}

Status deactivate(Blackboard &bb, std::string_view child, std::string_view requester,
                  bool operator_hold) {
  Shared &s = Access::shared(bb);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int i = r.find(child);
  if (i < 0) return not_registered(s, child);
  bool had = false;
  for (auto &h : r.c(i).holders) {
    if (!h.kind) continue;
    if (operator_hold || (h.kind == 1 && str(h.name, sizeof h.name) == requester)) {
      h.kind = 0;
      had = true;
    }
  }
  if (!had) {
    if (operator_hold) return {}; // nothing held it: already off
    return {Errc::not_found, "'" + std::string(requester) + "' does not hold '" +
                                 std::string(child) + "'"};
  }
  if (r.holders(i) == 0) r.drop(i);
  return {};
}

Status modulate(Blackboard &bb, std::string_view child, const Settings &st) {
  Shared &s = Access::shared(bb);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int i = r.find(child);
  if (i < 0) return not_registered(s, child);
  if (auto e = check_settings(r, i, st); !e) return e;
  apply_settings(r, i, st);
  return {};
}

Result<ComponentInfo> component(const Blackboard &cbb, std::string_view name) {
  Blackboard &bb = const_cast<Blackboard &>(cbb);
  Shared &s = Access::shared(bb);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int i = r.find(name);
  if (i < 0) return not_registered(s, name).error();
  return info_of(r, i);
}

std::vector<ComponentInfo> components(const Blackboard &cbb) {
  Blackboard &bb = const_cast<Blackboard &>(cbb);
  Shared &s = Access::shared(bb);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  std::vector<ComponentInfo> out;
  for (int i = 0; i < kMaxComponents; ++i)
    if (r.c(i).used) out.push_back(info_of(r, i));
  return out;
}

namespace detail {
// fbd, on a process death: its components are crashed, their actuators and subtrees released.
int release_components_of(Blackboard &bb, int proc_slot, std::int32_t pid) {
  Shared &s = Access::shared(bb);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int n = 0;
  for (int i = 0; i < kMaxComponents; ++i) {
    CompSlot &c = r.c(i);
    if (!c.used || c.proc_slot != proc_slot || c.pid != pid) continue;
    ComponentState st = r.state(i);
    if (st == ComponentState::not_running || st == ComponentState::crashed) continue;
    std::memcpy(c.previous, c.holders, sizeof c.previous);
    for (auto &h : c.holders) h.kind = 0;
    r.release_actuators(i);
    r.set_state(i, ComponentState::crashed);
    r.release_children_of(i);
    ++n;
  }
  return n;
}
} // namespace detail

} // namespace fb
