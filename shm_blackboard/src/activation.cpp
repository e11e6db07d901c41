#include "fb/activation.hpp"

#include <bit>
#include <cmath>
#include <cstring>
#include <thread>

#include "shared.hpp"
#include "var_access.hpp"

namespace fb {
using namespace detail;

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
  }
  return "?";
}

namespace {

std::string str(const char *c, std::size_t n) {
  return std::string(c, strnlen(c, n));
}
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
    if (s.hdr->clock_external) { // a lockstep wait sleeps on the clock: nudge it
      s.hdr->clock_tick.fetch_add(1);
      futex_wake(s.hdr->clock_tick);
    }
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
    for (std::uint32_t k = 0; k < a.n_cmd && k < 4; ++k) {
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
        (void)bb.write(h, std::span<const double>(cmd.safe, std::min<std::uint32_t>(cmd.len, 8)));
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
      n += h.kind != 0;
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
        if (h.kind == 1 && str(h.name, sizeof h.name) == pn) {
          h.kind = 0;
          had = true;
        }
      if (had && holders(k) == 0)
        drop(k);
    }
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

Status check_settings(Registry &r, int i, const Settings &st) {
  std::string cn = r.name(i);
  if (st.freq_hz != 0 && !(st.freq_hz > 0 && st.freq_hz <= 1000))
    return {Errc::invalid_argument, "freq for '" + cn + "': " + std::to_string(st.freq_hz) +
                                        " Hz is out of range (0, 1000]"};
  for (auto &[p, v] : st.params) {
    const ParamRec *spec = nullptr;
    for (std::uint32_t k = 0; k < r.c(i).n_params; ++k)
      if (str(r.c(i).params[k].name, sizeof r.c(i).params[k].name) == p)
        spec = &r.c(i).params[k];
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

void apply_settings(Registry &r, int i, const Settings &st) {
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

ComponentInfo info_of(Registry &r, int i) {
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
    if (h.kind)
      ci.holders.push_back({str(h.name, sizeof h.name), h.kind == 1});
  for (auto &h : c.previous)
    if (h.kind)
      ci.previous.push_back({str(h.name, sizeof h.name), h.kind == 1});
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

namespace {

// Outside the lock (declare takes it): the command variables, typed by their safe values.
Result<std::vector<Handle>> declare_commands(Blackboard &bb, const ActuatorSpec &a) {
  if (a.name.empty() || a.name.size() >= sizeof(ActSlot::name) || !validate_name(a.name))
    return Error{Errc::invalid_argument,
                 "bad actuator name '" + a.name + "': expected 1-23 chars of [A-Za-z0-9_.-/]"};
  if (a.commands.size() > std::size_t(kMaxCommandsPerActuator))
    return Error{Errc::invalid_argument, "actuator '" + a.name + "': at most " +
                                             std::to_string(kMaxCommandsPerActuator) + " commands"};
  std::vector<Handle> hs;
  for (auto &c : a.commands) {
    Type t = type_of(c.safe);
    bool ok = t == Type::boolean || t == Type::int64 || t == Type::float64 ||
              (t == Type::vector && std::get<std::vector<double>>(c.safe).size() <= 8);
    if (!ok)
      return Error{Errc::invalid_argument, "actuator '" + a.name + "': the safe value of '" +
                                               c.var +
                                               "' must be a bool, int, double or a vector "
                                               "of at most 8 doubles"};
    auto h = bb.declare(c.var, t);
    if (!h)
      return h.error();
    hs.push_back(*h);
  }
  return hs;
}

ActCmd to_cmd(const ActuatorCommand &c, Handle h) {
  ActCmd o{};
  o.var = h.index;
  o.gen = h.gen;
  o.type = std::uint32_t(type_of(c.safe));
  if (auto *v = std::get_if<std::vector<double>>(&c.safe)) {
    o.len = std::uint32_t(v->size());
    for (std::size_t k = 0; k < v->size() && k < 8; ++k)
      o.safe[k] = (*v)[k];
  } else if (auto *d = std::get_if<double>(&c.safe)) {
    o.safe[0] = *d;
  } else if (auto *n = std::get_if<std::int64_t>(&c.safe)) {
    o.safe[0] = double(*n);
  } else if (auto *b = std::get_if<bool>(&c.safe)) {
    o.safe[0] = *b ? 1 : 0;
  }
  return o;
}

// Under the lock. The first declaration with commands fixes them; an equal one is fine.
Status install_actuator(Registry &r, const ActuatorSpec &a, const std::vector<Handle> &hs) {
  int k = r.actuator(a.name, true);
  if (k < 0)
    return {Errc::full, "no room for actuator '" + a.name + "'"};
  ActSlot &as = r.acts()[k];
  if (a.commands.empty())
    return {};
  std::vector<ActCmd> want;
  for (std::size_t i = 0; i < a.commands.size(); ++i)
    want.push_back(to_cmd(a.commands[i], hs[i]));
  if (as.n_cmd) {
    bool same = as.n_cmd == want.size();
    for (std::size_t i = 0; same && i < want.size(); ++i)
      same = std::memcmp(&as.cmd[i], &want[i], sizeof(ActCmd)) == 0;
    if (same)
      return {};
    return {Errc::refused, "actuator '" + a.name +
                               "' is already declared with other commands "
                               "or safe values"};
  }
  for (std::size_t i = 0; i < want.size(); ++i) {
    std::uint32_t other = r.s.var(want[i].var).actuator.load();
    if (other && other != std::uint32_t(k + 1))
      return {Errc::refused, "'" + a.commands[i].var + "' already commands actuator '" +
                                 str(r.acts()[other - 1].name, sizeof as.name) + "'"};
  }
  for (std::size_t i = 0; i < want.size(); ++i) {
    as.cmd[i] = want[i];
    r.s.var(want[i].var).actuator.store(std::uint32_t(k + 1));
  }
  as.n_cmd = std::uint32_t(want.size());
  return {};
}

} // namespace

Status declare_actuator(Blackboard &bb, const ActuatorSpec &a) {
  Shared &s = Access::shared(bb);
  if (gone(s))
    return gone_error(s);
  auto hs = declare_commands(bb, a);
  if (!hs)
    return hs.status();
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  return install_actuator(r, a, *hs);
}

Status refuse_activation(Blackboard &bb, std::string_view name, std::string_view why) {
  Shared &s = Access::shared(bb);
  if (auto h = bb.declare(std::string(name) + "/error", Type::string))
    (void)bb.write(*h, why.substr(0, kMaxStringLen));
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int i = r.find(name);
  if (i < 0)
    return not_registered(s, name);
  ComponentState st = r.state(i);
  if (st != ComponentState::active && st != ComponentState::deactivating)
    return {};
  for (auto &h : r.c(i).holders)
    h.kind = 0;
  r.release_actuators(i);
  r.release_children_of(i);
  r.set_state(i, ComponentState::inactive);
  return {};
}

Status register_component(Blackboard &bb, const Registration &reg) {
  Shared &s = Access::shared(bb);
  if (gone(s))
    return gone_error(s);
  if (reg.name.empty() || reg.name.size() >= sizeof(CompSlot::name) ||
      reg.name.find('/') != std::string::npos || !validate_name(reg.name))
    return {Errc::invalid_argument,
            "bad component name '" + reg.name + "': expected 1-31 chars of [A-Za-z0-9_.-]"};
  if (reg.actuators.size() > std::size_t(kMaxActuatorsPerComponent))
    return {Errc::invalid_argument, "component '" + reg.name + "': at most " +
                                        std::to_string(kMaxActuatorsPerComponent) + " actuators"};
  if (reg.params.size() > std::size_t(kMaxParams))
    return {Errc::invalid_argument,
            "component '" + reg.name + "': at most " + std::to_string(kMaxParams) + " parameters"};
  // Variables first: declare takes the same lock.
  auto state_h = bb.declare(reg.name + "/state", Type::string);
  if (!state_h)
    return state_h.status();
  auto freq_h = bb.declare(reg.name + "/freq", Type::float64);
  if (!freq_h)
    return freq_h.status();
  auto err_h = bb.declare(reg.name + "/error", Type::string); // refuse_activation() writes it
  if (!err_h)
    return err_h.status();
  std::vector<std::vector<Handle>> cmd_h;
  for (auto &a : reg.actuators) {
    auto hs = declare_commands(bb, a);
    if (!hs)
      return hs.status();
    cmd_h.push_back(*hs);
  }
  if (bb.read(*freq_h)->seq == 0)
    (void)bb.write(*freq_h, reg.default_hz);
  std::vector<Handle> ph;
  for (auto &p : reg.params) {
    if (p.name.size() >= sizeof(ParamRec::name))
      return {Errc::invalid_argument, "parameter name '" + p.name + "' is too long"};
    auto h = bb.declare(reg.name + "/param/" + p.name, p.type);
    if (!h)
      return h.status();
    if (bb.read(*h)->seq == 0)
      (void)bb.write(*h, p.type == Type::boolean ? Value{p.def != 0}
                         : p.type == Type::int64 ? Value{std::int64_t(std::llround(p.def))}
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
      if (!r.c(k).used)
        i = k;
    if (i < 0)
      return {Errc::full, "blackboard '" + s.bb_name + "': all " + std::to_string(kMaxComponents) +
                              " component slots are in use"};
    new (&r.c(i)) CompSlot{};
    put(r.c(i).name, reg.name);
  }
  CompSlot &c = r.c(i);
  for (std::size_t a = 0; a < reg.actuators.size(); ++a)
    if (auto st = install_actuator(r, reg.actuators[a], cmd_h[a]); !st)
      return st;
  c.pid = s.pid;
  c.proc_slot = s.slot;
  c.default_hz = reg.default_hz;
  c.order = reg.order;
  c.ticking.store(0);
  c.n_act = std::uint32_t(reg.actuators.size());
  for (std::size_t a = 0; a < reg.actuators.size(); ++a)
    put(c.act[a], reg.actuators[a].name);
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
  // From now on every write of a parameter or of the frequency, by any path, is range-checked.
  auto guard = [&](Handle h, std::uint32_t kind, double lo, double hi) {
    VarSlot &v = s.var(h.index);
    v.range_lo_bits.store(std::bit_cast<std::uint64_t>(lo));
    v.range_hi_bits.store(std::bit_cast<std::uint64_t>(hi));
    v.ranged.store(kind);
  };
  guard(*freq_h, 2, 0, 1000);
  for (std::size_t k = 0; k < reg.params.size(); ++k)
    if (reg.params[k].min != 0 || reg.params[k].max != 0)
      guard(ph[k], 1, reg.params[k].min, reg.params[k].max);
  c.state_var = state_h->index;
  c.state_gen = state_h->gen;
  c.freq_var = freq_h->index;
  c.freq_gen = freq_h->gen;
  for (auto &h : c.holders)
    h.kind = 0;
  c.used = 1;
  r.set_state(i, ComponentState::inactive);
  return {};
}

Status finish_deactivation(Blackboard &bb, std::string_view name) {
  Shared &s = Access::shared(bb);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int i = r.find(name);
  if (i < 0)
    return not_registered(s, name);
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
    if (i < 0)
      return not_registered(s, name);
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
  if (i < 0)
    return not_registered(s, name);
  for (auto &h : r.c(i).holders)
    h.kind = 0;
  r.release_actuators(i);
  r.release_children_of(i);
  r.set_state(i, ComponentState::not_running);
  return {};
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
      int i = r.find(child);
      if (i < 0)
        return not_registered(s, child);
      ComponentState cs = r.state(i);
      if (cs == ComponentState::not_running || cs == ComponentState::crashed || !r.process_alive(i))
        return {
            Errc::not_found,
            "component '" + std::string(child) + "' is " +
                (cs == ComponentState::crashed || !r.process_alive(i) ? "crashed" : "not running") +
                ": nothing to activate"};
      if (!operator_hold) {
        int p = r.find(requester);
        if (p < 0 || r.state(p) != ComponentState::active)
          return {Errc::invalid_argument, "activate '" + std::string(child) + "': requester '" +
                                              std::string(requester) +
                                              "' is not an active component"};
        if (p == i)
          return {Errc::cycle, "a component cannot activate itself"};
      }
      if (auto e = check_settings(r, i, st); !e)
        return e;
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
            if (hh.kind)
              by += (by.empty() ? "" : ", ") + str(hh.name, sizeof hh.name);
          return {Errc::refused, "cannot activate '" + std::string(child) + "': actuator '" +
                                     str(r.c(i).act[a], sizeof r.c(i).act[a]) + "' is held by '" +
                                     r.name(hi) + "' (" + state_name(r.state(hi)) +
                                     (by.empty() ? "" : ", activated by " + by) + ")"};
        }
        if (wait_on.empty()) {
          int free_h = -1;
          for (int k = 0; k < kMaxHolders; ++k)
            if (r.c(i).holders[k].kind == 0 && free_h < 0)
              free_h = k;
          if (!held) {
            if (free_h < 0)
              return {Errc::full, "component '" + std::string(child) + "' already has " +
                                      std::to_string(kMaxHolders) + " holders"};
            r.c(i).holders[free_h].kind = operator_hold ? 2 : 1;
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
          if (cs == ComponentState::active)
            return {};
          r.c(i).activations++;
          granted = true;
          r.set_state(i, ComponentState::active);
        }
      }
    }
    if (granted)
      return await_start(bb, child, err_var, err_seq);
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
    if (!h.kind)
      continue;
    if (operator_hold || (h.kind == 1 && str(h.name, sizeof h.name) == requester)) {
      h.kind = 0;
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
    if (h.kind && str(h.name, sizeof h.name) == requester) {
      h.kind = 0;
      had = true;
    }
  if (!had)
    return {Errc::not_found,
            "'" + std::string(requester) + "' does not hold '" + std::string(child) + "'"};
  if (r.holders(i) == 0)
    r.drop(i);
  return {};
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

namespace detail {
// fbd, on a process death: its components are crashed, their actuators and subtrees released.
int release_components_of(Blackboard &bb, int proc_slot, std::int32_t pid) {
  Shared &s = Access::shared(bb);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int n = 0;
  for (int i = 0; i < kMaxComponents; ++i) {
    CompSlot &c = r.c(i);
    if (!c.used || c.proc_slot != proc_slot || c.pid != pid)
      continue;
    ComponentState st = r.state(i);
    if (st == ComponentState::not_running || st == ComponentState::crashed)
      continue;
    std::memcpy(c.previous, c.holders, sizeof c.previous);
    for (auto &h : c.holders)
      h.kind = 0;
    r.release_actuators(i);
    r.set_state(i, ComponentState::crashed);
    r.release_children_of(i);
    ++n;
  }
  return n;
}

int suspend_actuators_of(Blackboard &bb, int proc_slot, std::int32_t pid) {
  Shared &s = Access::shared(bb);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int n = 0;
  for (int i = 0; i < kMaxComponents; ++i) {
    CompSlot &c = r.c(i);
    if (!c.used || c.proc_slot != proc_slot || c.pid != pid)
      continue;
    for (int a = 0; a < kMaxActuators; ++a) {
      ActSlot &as = r.acts()[a];
      if (Registry::holder_of(as) != i + 1)
        continue;
      r.write_safe(as);
      Registry::set_holder(as, 0);
      as.suspended = i + 1;
      ++n;
    }
  }
  return n;
}

int resume_actuators_of(Blackboard &bb, int proc_slot, std::int32_t pid) {
  Shared &s = Access::shared(bb);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int n = 0;
  for (int i = 0; i < kMaxComponents; ++i) {
    CompSlot &c = r.c(i);
    if (!c.used || c.proc_slot != proc_slot || c.pid != pid)
      continue;
    bool lost = false, had = false;
    for (int a = 0; a < kMaxActuators; ++a) {
      ActSlot &as = r.acts()[a];
      if (as.suspended != i + 1)
        continue;
      had = true;
      as.suspended = 0;
      if (Registry::holder_of(as) == 0 && r.state(i) == ComponentState::active) {
        Registry::set_holder(as, i + 1);
        ++n;
      } else {
        lost = true;
      }
    }
    // Someone took an actuator while it was frozen: it cannot go on as it was.
    if (had && lost && r.state(i) == ComponentState::active) {
      for (auto &h : c.holders)
        h.kind = 0;
      r.drop(i);
    }
  }
  return n;
}

} // namespace detail

} // namespace fb
