#include "fb/component.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "fb/codec/json.hpp"
#include "fb/os.hpp"

#include "fb/step_order.hpp"
#include "fb/usage.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <mutex>
#include <pthread.h>
#include <stdexcept>
#include <thread>

namespace fb {

namespace {

std::string num(double d) {
  return to_string(Value{d});
}

// "./x" names a variable under the component's own name (so --name instances do not collide).
std::string full(const std::string &comp, const std::string &var) {
  return var.rfind("./", 0) == 0 ? comp + "/" + var.substr(2) : var;
}

double cpu_s() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + double(ts.tv_nsec) / 1e9;
}

} // namespace

// Ordered: a person reading --contract sees the name first and the children last.
std::string contract_json(const Contract &c) {
  using json = nlohmann::ordered_json;
  auto ports = [&](const std::vector<Port> &ps) {
    json a = json::array();
    for (auto &p : ps) {
      json o = {{"name", full(c.name, p.name)}, {"type", type_name(p.type)}, {"doc", p.doc}};
      if (p.min != 0 || p.max != 0)
        o["min"] = p.min, o["max"] = p.max;
      if (p.feedback)
        o["feedback"] = true;
      a.push_back(std::move(o));
    }
    return a;
  };
  json actuators = json::array(), params = json::array();
  for (auto &a : c.actuators)
    actuators.push_back(a.name);
  for (auto &p : c.params)
    params.push_back(codec::to_json<json>(p));
  json o = {{"name", c.name},
            {"doc", c.doc},
            {"freq_hz", c.freq_hz},
            {"order", c.order},
            {"actuators", actuators},
            {"inputs", ports(c.inputs)},
            {"outputs", ports(c.outputs)},
            {"params", params},
            {"children", c.children}};
  return o.dump(-1, ' ', false, json::error_handler_t::replace);
}

double Component::param(std::string_view p) const {
  for (auto &[n, h] : params_)
    if (n == p) {
      auto r = bb_->read_as<double>(h);
      return r ? r->value : 0.0;
    }
  throw std::invalid_argument("'" + std::string(p) + "' is not a parameter of " + name() +
                              " (see its contract)");
}

Handle Component::port(std::string_view var) const {
  std::string f = full(name(), std::string(var));
  for (auto &[n, h] : ports_)
    if (n == f)
      return h;
  throw std::invalid_argument("'" + std::string(var) + "' is not a port of " + name() +
                              " (see its contract)");
}

namespace detail {

Binding::Binding(Component *c, Kind k, std::string name, Type t)
    : c_(c), kind_(k), name_(std::move(name)), type_(t) {
  c->bindings_.push_back(this);
}

Status Binding::check_age(std::uint64_t seq, std::uint64_t stamp_ns, double max_age_s,
                          double &age_s) const {
  std::uint64_t now = c_->bb().now_ns();
  age_s = double(now - std::min(now, stamp_ns)) / 1e9;
  if (seq == 0) // the name is looked up for the message only, never on the read path
    return {Errc::not_found, "input '" + c_->bb().name(h_) + "' was never written"};
  if (age_s > max_age_s)
    return {Errc::timeout, "input '" + c_->bb().name(h_) + "' is " + num(age_s) +
                               " s old (at most " + num(max_age_s) + " s)"};
  return {};
}

void Binding::count_write(const Status &st) const {
  if (!st)
    ++c_->write_errors_;
}

} // namespace detail

namespace {

const char *kind_name(detail::Binding::Kind k) {
  return k == detail::Binding::input    ? "input"
         : k == detail::Binding::output ? "output"
                                        : "parameter";
}

// Every typed member against the contract: the same name (after ./ expansion) in the list of its
// kind, the same type. Before the process attaches: a misspelt member is one line and exit 1.
Status check_members(const std::vector<detail::Binding *> &bs, const Contract &k) {
  for (auto *b : bs) {
    std::string listed;
    Type declared = Type::none;
    auto consider = [&](const std::string &n, Type t, bool same) {
      listed += (listed.empty() ? "" : ", ") + n;
      if (same)
        declared = t;
    };
    if (b->kind() == detail::Binding::param)
      for (auto &p : k.params)
        consider(p.name, p.type, p.name == b->declared());
    else
      for (auto &p : b->kind() == detail::Binding::input ? k.inputs : k.outputs)
        consider(p.name, p.type, full(k.name, p.name) == full(k.name, b->declared()));
    std::string what = k.name + ": " + kind_name(b->kind()) + " '" + b->declared() + "'";
    if (declared == Type::none)
      return {Errc::invalid_argument, what + " is not in the contract (its " +
                                          kind_name(b->kind()) +
                                          "s: " + (listed.empty() ? "none" : listed) + ")"};
    if (declared != b->type())
      return {Errc::type_mismatch, what + " is read as " + type_name(b->type()) +
                                       ", the contract declares " + type_name(declared)};
  }
  return {};
}

} // namespace

Status Component::activate(std::string_view child, const Settings &s) {
  return fb::activate(*bb_, child, name(), false, s);
}
Status Component::deactivate(std::string_view child) {
  return fb::deactivate(*bb_, child, name(), false);
}
Status Component::modulate(std::string_view child, const Settings &s) {
  return fb::modulate(*bb_, child, s);
}
Status Component::connect(std::string_view src, std::string_view dst, double gain, double offset) {
  return bb_->connect(src, dst, gain, offset);
}

// Per-step statistics over a sliding window, like ROS 2 topic statistics.
class Stats {
public:
  // Declared before the component registers, so it can fail cleanly.
  static Result<Stats> make(Blackboard &bb, const std::string &n) {
    Stats st(bb);
    for (const char *k :
         {"rate_hz", "jitter_us_min", "jitter_us_max", "jitter_us_mean", "jitter_us_std",
          "step_us_mean", "step_us_max", "cpu_s", "jitter_us_p99", "cpu_pct"}) {
      auto h = bb.declare(n + "/stats/" + k, Type::float64);
      if (!h)
        return h.error();
      st.d_.push_back(*h);
    }
    auto o = bb.declare(n + "/stats/overruns", Type::int64);
    if (!o)
      return o.error();
    auto s = bb.declare(n + "/stats/steps", Type::int64);
    if (!s)
      return s.error();
    auto w = bb.declare(n + "/stats/write_errors", Type::int64);
    if (!w)
      return w.error();
    st.overruns_ = *o;
    st.steps_ = *s;
    st.write_errors_ = *w;
    return st;
  }
  void reset() {
    periods_.clear();
    wall_periods_.clear();
    durations_.clear();
    last_start_ = 0;
    last_mono_ = 0;
  }
  // start_ns on the blackboard's clock, start_mono on CLOCK_MONOTONIC: in lockstep the first is
  // exact by construction (the clock releases the step), the second is what the step really saw.
  void record(std::uint64_t start_ns, std::int64_t start_mono, double step_us, double period_s,
              std::uint64_t steps, std::uint64_t write_errors) {
    if (last_start_)
      periods_.push_back(double(start_ns - last_start_) / 1e9);
    if (last_mono_)
      wall_periods_.push_back(double(start_mono - last_mono_) / 1e9);
    last_start_ = start_ns;
    last_mono_ = start_mono;
    durations_.push_back(step_us);
    if (periods_.size() > 100)
      periods_.erase(periods_.begin());
    if (wall_periods_.size() > 100)
      wall_periods_.erase(wall_periods_.begin());
    if (durations_.size() > 100)
      durations_.erase(durations_.begin());
    if (step_us > period_s * 1e6)
      ++overruns_n_;
    // Publish at most ~100 times a second.
    if (++since_ > std::max(1.0, 0.01 / period_s)) {
      since_ = 0;
      publish(period_s, steps, write_errors);
    }
  }
  void publish(double period_s, std::uint64_t steps, std::uint64_t write_errors) {
    double mean = 0, mn = 1e30, mx = -1e30, var = 0;
    for (double p : periods_)
      mean += p;
    if (!periods_.empty())
      mean /= double(periods_.size());
    for (double p : periods_) {
      double j = (p - period_s) * 1e6;
      mn = std::min(mn, j);
      mx = std::max(mx, j);
      var += (p - mean) * (p - mean);
    }
    double sd = periods_.size() > 1 ? std::sqrt(var / double(periods_.size() - 1)) * 1e6 : 0;
    double dm = 0, dmax = 0;
    for (double d : durations_) {
      dm += d;
      dmax = std::max(dmax, d);
    }
    if (!durations_.empty())
      dm /= double(durations_.size());
    bool have = !periods_.empty();
    update_cpu_pct();
    double vals[] = {have ? 1.0 / mean : 0,
                     have ? mn : 0,
                     have ? mx : 0,
                     have ? (mean - period_s) * 1e6 : 0,
                     sd,
                     dm,
                     dmax,
                     cpu_s(),
                     wall_jitter_p99(period_s),
                     cpu_pct_};
    for (std::size_t i = 0; i < d_.size(); ++i)
      (void)bb_->write(d_[i], vals[i]);
    (void)bb_->write(overruns_, std::int64_t(overruns_n_));
    (void)bb_->write(steps_, std::int64_t(steps));
    (void)bb_->write(write_errors_, std::int64_t(write_errors));
  }

private:
  explicit Stats(Blackboard &bb) : bb_(&bb) {}
  // The 99th percentile of |wall period - expected| in µs: expected is the nominal period on the
  // wall clock, and the mean wall period in lockstep (the simulator sets the pace there).
  double wall_jitter_p99(double period_s) const {
    if (wall_periods_.size() < 2)
      return 0;
    double expected = period_s;
    if (bb_->clock_mode() != ClockMode::wall) {
      expected = 0;
      for (double p : wall_periods_)
        expected += p;
      expected /= double(wall_periods_.size());
    }
    std::vector<double> dev;
    dev.reserve(wall_periods_.size());
    for (double p : wall_periods_)
      dev.push_back(std::abs(p - expected) * 1e6);
    auto k = dev.begin() + std::ptrdiff_t(std::ceil(0.99 * double(dev.size())) - 1);
    std::nth_element(dev.begin(), k, dev.end());
    return *k;
  }
  // The process's CPU over the last second or more of wall time, in % of one core (in any clock
  // mode: the blackboard's clock may be simulated).
  void update_cpu_pct() {
    std::int64_t now = mono_ns();
    double cpu = cpu_s();
    if (cpu_at_mono_ == 0) {
      cpu_at_mono_ = now, cpu_at_ = cpu;
      return;
    }
    if (now - cpu_at_mono_ < 1000000000)
      return;
    cpu_pct_ = 100 * (cpu - cpu_at_) / (double(now - cpu_at_mono_) / 1e9);
    cpu_at_mono_ = now, cpu_at_ = cpu;
  }
  Blackboard *bb_;
  std::vector<Handle> d_;
  Handle overruns_, steps_, write_errors_;
  std::vector<double> periods_, wall_periods_, durations_;
  std::uint64_t last_start_ = 0;
  std::int64_t last_mono_ = 0, cpu_at_mono_ = 0;
  double cpu_at_ = 0, cpu_pct_ = 0;
  std::uint64_t overruns_n_ = 0;
  double since_ = 1e9;
};

// Exit statuses of a component process (see fb/component.hpp).
enum Exit { kOk = 0, kBadInput = 1, kRefused = 3, kGone = 4 };

class Runtime {
public:
  static int run(int argc, char **argv, Contract contract, std::unique_ptr<Component> comp) {
    CLI::App app{contract.name + ": " +
                 (contract.doc.empty() ? "a followball component" : contract.doc)};
    RunOptions o;
    app.add_option("-b,--blackboard", o.blackboard,
                   "blackboard name (default $FB_BLACKBOARD or 'default')");
    app.add_option("--name", o.name, "register under another name (several instances)");
    app.add_flag("--reattach", o.reattach,
                 "when fbd goes away, wait for a new one and register again (inactive)");
    app.add_option("--heartbeat-ms", o.heartbeat_ms,
                   "while active, fbd marks it hung after this long without a step "
                   "(default 3 periods + 100 ms)")
        ->check(CLI::Range(1.0, 3.6e6));
    bool print = false;
    app.add_flag("--contract", print, "print the contract as JSON and exit");
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError &e) {
      return usage_error(app, e, prog());
    }
    if (!o.name.empty())
      contract.name = o.name;
    if (print) {
      std::printf("%s\n", contract_json(contract).c_str());
      return 0;
    }
    return run(o, std::move(contract), std::move(comp));
  }

  static int run(const RunOptions &o, Contract contract, std::unique_ptr<Component> comp) {
    if (!o.name.empty())
      contract.name = o.name;
    if (auto st = check_members(comp->bindings_, contract); !st) {
      std::fprintf(stderr, "%s: %s\n", prog(), st.message().c_str());
      return kBadInput;
    }
    // Signals go to a thread that unregisters us, which wakes whatever the main loop waits on.
    sigset_t mask;
    sigemptyset(&mask);
    sigaddset(&mask, SIGINT);
    sigaddset(&mask, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &mask, nullptr);
    Shutdown sd;
    sd.name = contract.name;
    std::thread sig([&sd, mask] { sd.on_signal(mask); });
    sig.detach();
    int rc = kOk;
    for (bool first = true;; first = false) {
      auto att = attach(o, contract.name, first, sd);
      if (!att) {
        if (!sd.stop)
          std::fprintf(stderr, "%s: %s\n", prog(), att.message().c_str());
        rc = sd.stop ? kOk : kGone;
        break;
      }
      Blackboard bb = std::move(*att);
      rc = session(bb, *comp, contract, o, sd);
      sd.detach(bb);
      if (rc != kGone || !o.reattach || sd.stop)
        break;
      std::fprintf(stderr, "%s: waiting for a new fbd on '%s' (--reattach)\n", prog(),
                   bb.blackboard_name().c_str());
    }
    sd.finish();
    return rc;
  }

private:
  static const char *prog() { return program_invocation_short_name; }

  // The signal thread and main share the current attachment: the thread unregisters the
  // component (which wakes the main loop); main never unmaps a segment while the thread is in
  // it (a lock held in memory that is no longer mapped when the thread dies is never handed on).
  struct Shutdown {
    std::string name;
    std::mutex mu;
    Blackboard *bb = nullptr;
    bool unregistered = false;
    std::atomic<bool> stop{false};
    void on_signal(sigset_t mask) {
      int s = 0;
      sigwait(&mask, &s);
      {
        std::lock_guard<std::mutex> g(mu);
        stop = true;
        if (bb && !unregistered)
          (void)unregister_component(*bb, name);
        unregistered = true;
      }
      // A step that never returns must not keep the process alive: the launcher waits on us.
      std::this_thread::sleep_for(std::chrono::seconds(2));
      std::fprintf(stderr, "%s: step() did not return within 2 s of %s; exiting\n", prog(),
                   strsignal(s));
      std::_Exit(0);
    }
    void use(Blackboard &b) {
      std::lock_guard<std::mutex> g(mu);
      bb = &b;
      unregistered = stop.load();
    }
    void detach(Blackboard &b) {
      std::lock_guard<std::mutex> g(mu);
      if (bb == &b && !unregistered)
        (void)unregister_component(b, name);
      bb = nullptr;
    }
    void finish() { std::lock_guard<std::mutex> g(mu); } // the thread is out of any segment
  };

  // With --reattach after a loss: every 100 ms until a new fbd serves the name (or a signal).
  static Result<Blackboard> attach(const RunOptions &o, const std::string &n, bool first,
                                   Shutdown &sd) {
    for (;;) {
      auto att = Blackboard::attach(o.blackboard, n);
      if (att || first || !o.reattach || sd.stop || att.code() != Errc::no_daemon)
        return att;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }

  // Every variable is declared before the component registers: once registered it never fails
  // for want of a variable (a full blackboard is one line and status 3, not an abort).
  static int session(Blackboard &bb, Component &comp, const Contract &contract, const RunOptions &o,
                     Shutdown &sd) {
    comp.bb_ = &bb;
    comp.contract_ = contract;
    comp.ports_.clear();
    comp.params_.clear();
    const std::string &n = contract.name;
    auto bad = [&](const Status &st) {
      std::fprintf(stderr, "%s: %s\n", prog(), st.message().c_str());
      return st.code() == Errc::no_daemon                                              ? kGone
             : st.code() == Errc::invalid_argument || st.code() == Errc::type_mismatch ? kBadInput
                                                                                       : kRefused;
    };
    for (auto *ports : {&contract.inputs, &contract.outputs})
      for (auto &p : *ports) {
        auto h = bb.declare(full(n, p.name), p.type);
        if (!h)
          return bad(h.status());
        comp.ports_.emplace_back(full(n, p.name), *h);
      }
    auto stats = Stats::make(bb, n);
    if (!stats)
      return bad(stats.status());
    auto order_h = bb.declare(n + "/step_order", Type::int64);
    if (!order_h)
      return bad(order_h.status());
    publish_contract(bb, contract); // before registering: a registered component has a contract
    Registration reg{n, contract.freq_hz, contract.order, contract.actuators, contract.params};
    if (auto st = register_component(bb, reg); !st)
      return bad(st);
    sd.use(bb);
    for (auto &p : contract.params) {
      auto h = bb.find(n + "/param/" + p.name);
      if (!h)
        return bad(h.status());
      comp.params_.emplace_back(p.name, *h);
    }
    bind(comp);
    int rc = loop(bb, comp, contract, o, *stats, sd.stop);
    if (rc == kGone)
      std::fprintf(stderr, "%s: %s\n", prog(), gone_line(bb).c_str());
    return rc;
  }

  // The typed members get their handles (check_members() has matched every one already).
  static void bind(Component &comp) {
    const std::string &n = comp.name();
    for (auto *b : comp.bindings_) {
      auto &list = b->kind() == detail::Binding::param ? comp.params_ : comp.ports_;
      std::string key =
          b->kind() == detail::Binding::param ? b->declared() : full(n, b->declared());
      for (auto &[name, h] : list)
        if (name == key)
          b->h_ = h;
    }
  }

  // This tick's place among the components registered now (fb/step_order.hpp): after every
  // writer of what it reads. Published as Name/step_order.
  static int step_order(Blackboard &bb, const Contract &k) {
    std::vector<Dataflow> df{dataflow_of(k)};
    for (auto &c : components(bb)) {
      if (c.name == k.name || c.state == ComponentState::not_running ||
          c.state == ComponentState::crashed)
        continue;
      auto h = bb.find(c.name + "/contract");
      auto v = h ? bb.view(*h) : Result<BlobView>(h.error());
      if (!v)
        continue;
      auto bytes = v->data();
      if (auto d = parse_dataflow({reinterpret_cast<const char *>(bytes.data()), bytes.size()}))
        df.push_back(std::move(*d));
    }
    StepOrders so = step_orders(df);
    if (!so.cycle.empty()) {
      std::string names;
      for (auto &c : so.cycle)
        names += (names.empty() ? "" : ", ") + c;
      std::fprintf(stderr,
                   "%s: step order: %s read what each other write (a cycle): declared "
                   "orders used\n",
                   prog(), names.c_str());
    }
    int o = so.order[k.name];
    if (auto h = bb.find(k.name + "/step_order"))
      (void)bb.write(*h, std::int64_t(o));
    return o;
  }

  static std::string gone_line(Blackboard &bb) {
    auto st = bb.alive();
    return st ? "blackboard '" + bb.blackboard_name() + "' is gone" : st.message();
  }

  static void publish_contract(Blackboard &bb, const Contract &c) {
    std::string js = contract_json(c);
    auto h = bb.declare(c.name + "/contract", Type::blob);
    if (!h)
      return;
    auto l = bb.loan(*h, js.size());
    if (!l)
      return;
    std::memcpy(l->data().data(), js.data(), js.size());
    l->header().size = std::uint32_t(js.size());
    (void)bb.publish(std::move(*l));
  }

  static int loop(Blackboard &bb, Component &c, const Contract &k, const RunOptions &o,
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
          std::fprintf(stderr, "%s: %s refused the activation: %s\n", prog(), n.c_str(),
                       refusal.message().c_str());
          (void)refuse_activation(bb, n, refusal.message());
          continue;
        }
        stats.reset();
        int rc = active(bb, c, k, o, *state_h, *freq_h, stats, stop);
        bb.heartbeat(0); // not stepping: not watched
        int rd = guarded(bb, k, "on_deactivate", [&] { c.on_deactivate(); });
        (void)finish_deactivation(bb, n);
        if (rc)
          return rc;
        if (rd > 0)
          return rd;
        continue;
      }
      if (info->state == ComponentState::deactivating) { // activated and dropped before we ran
        (void)finish_deactivation(bb, n);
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
  static int guarded(Blackboard &bb, const Contract &k, const char *what, F &&fn) {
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
    std::fprintf(stderr, "%s: %s: %s() threw: %s\n", prog(), k.name.c_str(), what, why.c_str());
    std::string msg = std::string(what) + "() threw: " + why;
    if (std::string_view(what) == "step")
      (void)fail_component(bb, k.name, msg);
    else
      (void)refuse_activation(bb, k.name, msg);
    return kOk;
  }

  static std::uint32_t heartbeat_ms(const RunOptions &o, double hz) {
    if (o.heartbeat_ms > 0)
      return std::uint32_t(std::llround(o.heartbeat_ms));
    return std::uint32_t(std::llround(3000.0 / hz + 100.0));
  }

  static int active(Blackboard &bb, Component &c, const Contract &k, const RunOptions &o,
                    Handle state_h, Handle freq_h, Stats &stats, std::atomic<bool> &stop) {
    auto f0 = bb.read_as<double>(freq_h);
    if (!f0)
      return f0.code() == Errc::no_daemon ? kGone : kRefused;
    double hz = f0->value > 0 ? f0->value : k.freq_hz;
    Periodic p{
        hz,     bb.clock_mode() == ClockMode::external, step_order(bb, k), WaitMode::block, 50,
        state_h};
    auto sub = bb.subscribe_periodic(p);
    if (!sub) {
      // Refused, not exited: the activation fails with this message and we stay available.
      if (sub.code() == Errc::no_daemon)
        return kGone;
      std::fprintf(stderr, "%s: cannot step: %s\n", prog(), sub.message().c_str());
      (void)refuse_activation(bb, k.name, sub.message());
      return kOk;
    }
    (void)set_ticking(bb, k.name, true);
    struct Untick { // however active() ends, it is not ticking any more
      Blackboard &bb;
      const std::string &n;
      ~Untick() { (void)set_ticking(bb, n, false); }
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
};

int run_component(int argc, char **argv, Contract contract, std::unique_ptr<Component> c) {
  return Runtime::run(argc, argv, std::move(contract), std::move(c));
}
int run_component(const RunOptions &o, Contract contract, std::unique_ptr<Component> c) {
  return Runtime::run(o, std::move(contract), std::move(c));
}

} // namespace fb
