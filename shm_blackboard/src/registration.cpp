// What components and fbd do to the activation tree: register a component with its actuators
// and parameters, refuse or finish an activation, and, for fbd, release what a dead process
// held and suspend or resume what a hung one holds.
#include "fb/activation.hpp"
#include "fb/runtime_protocol.hpp"

#include <algorithm>
#include <bit>
#include <iterator>
#include <tuple>

#include "registry.hpp"

namespace fb {
using namespace detail;
using namespace registry;

namespace {

// Outside the lock (declare takes it): the command variables, typed by their safe values.
Result<std::vector<Handle>> declare_commands(Blackboard &bb, const ActuatorSpec &a) {
  if (a.name.empty() || a.name.size() >= sizeof(ActSlot::name) || !validate_name(a.name))
    return Error{Errc::invalid_argument, "bad actuator name '" + a.name + "': expected 1-" +
                                             std::to_string(kActuatorNameBytes - 1) +
                                             " chars of [A-Za-z0-9_.-/]"};
  if (a.commands.size() > std::size_t(kMaxCommandsPerActuator))
    return Error{Errc::invalid_argument, "actuator '" + a.name + "': at most " +
                                             std::to_string(kMaxCommandsPerActuator) + " commands"};
  std::vector<Handle> hs;
  for (auto &c : a.commands) {
    Type t = type_of(c.safe);
    bool ok =
        t == Type::boolean || t == Type::int64 || t == Type::float64 ||
        (t == Type::vector && std::get<std::vector<double>>(c.safe).size() <= kMaxSafeVectorLen);
    if (!ok)
      return Error{Errc::invalid_argument, "actuator '" + a.name + "': the safe value of '" +
                                               c.var +
                                               "' must be a bool, int, double or a vector "
                                               "of at most " +
                                               std::to_string(kMaxSafeVectorLen) + " doubles"};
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
    for (std::size_t k = 0; k < v->size() && k < kMaxSafeVectorLen; ++k)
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

// Field by field: doubles have no unique byte representation (0.0 and -0.0 are one safe value).
bool same_command(const ActCmd &a, const ActCmd &b) {
  return a.var == b.var && a.gen == b.gen && a.type == b.type && a.len == b.len &&
         std::equal(std::begin(a.safe), std::end(a.safe), std::begin(b.safe));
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
      same = same_command(as.cmd[i], want[i]);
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
    take_ownership(r.s, r.s.var(want[i].var));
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

namespace {
Status stop_with(Blackboard &bb, std::string_view name, std::string_view why, ComponentState to) {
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
    h.kind = kHolderNone;
  r.release_actuators(i);
  r.release_children_of(i);
  r.set_state(i, to);
  return {};
}
} // namespace

Status refuse_activation(Blackboard &bb, std::string_view name, std::string_view why) {
  return stop_with(bb, name, why, ComponentState::inactive);
}

Status fail_component(Blackboard &bb, std::string_view name, std::string_view why) {
  return stop_with(bb, name, why, ComponentState::error);
}

namespace {

Status check_registration(const Registration &reg) {
  if (reg.name.empty() || reg.name.size() >= sizeof(CompSlot::name) ||
      reg.name.find('/') != std::string::npos || !validate_name(reg.name))
    return {Errc::invalid_argument, "bad component name '" + reg.name + "': expected 1-" +
                                        std::to_string(kComponentNameBytes - 1) +
                                        " chars of [A-Za-z0-9_.-]"};
  if (reg.actuators.size() > std::size_t(kMaxActuatorsPerComponent))
    return {Errc::invalid_argument, "component '" + reg.name + "': at most " +
                                        std::to_string(kMaxActuatorsPerComponent) + " actuators"};
  if (reg.params.size() > std::size_t(kMaxParams))
    return {Errc::invalid_argument,
            "component '" + reg.name + "': at most " + std::to_string(kMaxParams) + " parameters"};
  for (auto &p : reg.params)
    if (p.name.size() >= sizeof(ParamRec::name))
      return {Errc::invalid_argument, "parameter name '" + p.name + "' is too long"};
  return {};
}

// A component's variables, declared before its slot is taken (declare takes the same lock).
struct ComponentVars {
  Handle state, freq, error;
  std::vector<std::vector<Handle>> commands; // per actuator
  std::vector<Handle> params;
};

Result<ComponentVars> declare_component_vars(Blackboard &bb, const Registration &reg) {
  ComponentVars v;
  for (auto [h, suffix, t] :
       {std::tuple{&v.state, "/state", Type::string}, std::tuple{&v.freq, "/freq", Type::float64},
        std::tuple{&v.error, "/error", Type::string}}) {
    auto d = bb.declare(reg.name + suffix, t); // /error: refuse_activation() writes it
    if (!d)
      return d.error();
    *h = *d;
  }
  for (auto &a : reg.actuators) {
    auto hs = declare_commands(bb, a);
    if (!hs)
      return hs.error();
    v.commands.push_back(*hs);
  }
  if (bb.read(v.freq)->seq == 0)
    (void)bb.write(v.freq, reg.default_hz);
  for (auto &p : reg.params) {
    auto h = bb.declare(reg.name + "/param/" + p.name, p.type);
    if (!h)
      return h.error();
    if (bb.read(*h)->seq == 0)
      (void)bb.write(*h, p.type == Type::boolean ? Value{p.def != 0}
                         : p.type == Type::int64 ? Value{std::int64_t(std::llround(p.def))}
                                                 : Value{p.def});
    v.params.push_back(*h);
  }
  return v;
}

// Under the lock: the slot of that name (a restart takes its old one), or a free one.
Result<int> claim_slot(Registry &r, const Registration &reg) {
  int i = r.find(reg.name);
  if (i >= 0) {
    ComponentState st = r.state(i);
    if (st != ComponentState::not_running && st != ComponentState::crashed && r.process_alive(i) &&
        r.c(i).pid != r.s.pid)
      return Error{Errc::exists, "component '" + reg.name + "' is already running (pid " +
                                     std::to_string(r.c(i).pid) + ")"};
    return i;
  }
  for (int k = 0; k < kMaxComponents && i < 0; ++k)
    if (!r.c(k).used)
      i = k;
  if (i < 0)
    return Error{Errc::full, "blackboard '" + r.s.bb_name + "': all " +
                                 std::to_string(kMaxComponents) + " component slots are in use"};
  new (&r.c(i)) CompSlot{};
  put(r.c(i).name, reg.name);
  return i;
}

// From now on every write of a parameter or of the frequency, by any path, is range-checked.
void guard_range(Shared &s, Handle h, RangeKind kind, double lo, double hi) {
  VarSlot &v = s.var(h.index);
  v.range_lo_bits.store(std::bit_cast<std::uint64_t>(lo));
  v.range_hi_bits.store(std::bit_cast<std::uint64_t>(hi));
  v.ranged.store(kind);
  take_ownership(s, v); // the component's now, whoever declared it first
}

void fill_slot(Registry &r, CompSlot &c, const Registration &reg, const ComponentVars &v) {
  c.pid = r.s.pid;
  c.proc_slot = r.s.slot;
  c.default_hz = reg.default_hz;
  c.order = reg.order;
  c.ticking.store(0);
  c.n_act = std::uint32_t(reg.actuators.size());
  for (std::size_t a = 0; a < reg.actuators.size(); ++a)
    put(c.act[a], reg.actuators[a].name);
  c.n_params = std::uint32_t(reg.params.size());
  for (std::size_t k = 0; k < reg.params.size(); ++k) {
    const ParamSpec &p = reg.params[k];
    ParamRec &pr = c.params[k];
    put(pr.name, p.name);
    pr.type = std::uint32_t(p.type);
    pr.def = p.def, pr.min = p.min, pr.max = p.max;
    pr.var = v.params[k].index, pr.gen = v.params[k].gen;
    if (p.min != 0 || p.max != 0)
      guard_range(r.s, v.params[k], kRangeParam, p.min, p.max);
  }
  guard_range(r.s, v.freq, kRangeFreq, 0, kMaxFreqHz);
  c.state_var = v.state.index, c.state_gen = v.state.gen;
  c.freq_var = v.freq.index, c.freq_gen = v.freq.gen;
  for (auto &h : c.holders)
    h.kind = kHolderNone;
}

} // namespace

Status register_component(Blackboard &bb, const Registration &reg) {
  Shared &s = Access::shared(bb);
  if (gone(s))
    return gone_error(s);
  if (auto st = check_registration(reg); !st)
    return st;
  auto vars = declare_component_vars(bb, reg);
  if (!vars)
    return vars.status();
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  auto i = claim_slot(r, reg);
  if (!i)
    return i.status();
  for (std::size_t a = 0; a < reg.actuators.size(); ++a)
    if (auto st = install_actuator(r, reg.actuators[a], vars->commands[a]); !st)
      return st;
  CompSlot &c = r.c(*i);
  fill_slot(r, c, reg, *vars);
  c.used = 1;
  r.set_state(*i, ComponentState::inactive);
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
    h.kind = kHolderNone;
  r.release_actuators(i);
  r.release_children_of(i);
  r.set_state(i, ComponentState::not_running);
  return {};
}

namespace detail {

namespace {
// Under the lock: f(r, i) for each component the process (proc_slot, pid) registered; the sum of
// what f returns.
template <class F> int each_component_of(Blackboard &bb, int proc_slot, std::int32_t pid, F &&f) {
  Shared &s = Access::shared(bb);
  LockGuard g(s.hdr->meta_lock);
  Registry r{s, bb};
  int n = 0;
  r.for_each_of(proc_slot, pid, [&](int i) { n += f(r, i); });
  return n;
}
} // namespace

// fbd, on a process death: its components are crashed, their actuators and subtrees released.
int release_components_of(Blackboard &bb, int proc_slot, std::int32_t pid) {
  return each_component_of(bb, proc_slot, pid, [](Registry &r, int i) {
    ComponentState st = r.state(i);
    if (st == ComponentState::not_running || st == ComponentState::crashed)
      return 0;
    CompSlot &c = r.c(i);
    std::memcpy(c.previous, c.holders, sizeof c.previous);
    for (auto &h : c.holders)
      h.kind = kHolderNone;
    r.release_actuators(i);
    r.set_state(i, ComponentState::crashed);
    r.release_children_of(i);
    return 1;
  });
}

// fbd, on a hang: the actuators go safe and free, remembered as suspended by their holder.
int suspend_actuators_of(Blackboard &bb, int proc_slot, std::int32_t pid) {
  return each_component_of(bb, proc_slot, pid, [](Registry &r, int i) {
    int n = 0;
    for (int a = 0; a < kMaxActuators; ++a) {
      ActSlot &as = r.acts()[a];
      if (Registry::holder_of(as) != i + 1)
        continue;
      r.write_safe(as);
      Registry::set_holder(as, 0);
      as.suspended = i + 1;
      ++n;
    }
    return n;
  });
}

// fbd, when a hung process steps again: it gets back what nobody took meanwhile.
int resume_actuators_of(Blackboard &bb, int proc_slot, std::int32_t pid) {
  return each_component_of(bb, proc_slot, pid, [](Registry &r, int i) {
    int n = 0;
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
      for (auto &h : r.c(i).holders)
        h.kind = kHolderNone;
      r.drop(i);
    }
    return n;
  });
}

} // namespace detail

} // namespace fb
