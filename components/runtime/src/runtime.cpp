// run_component's process: the command line, signals, attaching (and --reattach), registering,
// and the step order this component takes.
#include "runtime.hpp"

#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <pthread.h>
#include <thread>

#include "fb/logging.hpp"
#include "fb/step_order.hpp"
#include "fb/usage.hpp"
#include "stats.hpp"

namespace fb {

int Runtime::run(int argc, char **argv, Contract contract, std::unique_ptr<Component> comp) {
  CLI::App app{contract.name + ": " +
               (contract.doc.empty() ? "a followball component" : contract.doc)};
  RunOptions o;
  app.add_option("-b,--blackboard", o.blackboard,
                 "blackboard name (default $FB_BLACKBOARD or 'default')");
  app.add_option("--name", o.name, "register under another name (several instances)");
  std::vector<std::string> remaps;
  app.add_option("--remap", remaps,
                 "FROM=TO: read every name under FROM as under TO (ports, children, actuators)");
  app.add_flag("--reattach", o.reattach,
               "when fbd goes away, wait for a new one and register again (inactive)");
  app.add_option("--heartbeat-ms", o.heartbeat_ms,
                 "while active, fbd marks it hung after this long without a step "
                 "(default 3 periods + 100 ms)")
      ->check(CLI::Range(1.0, 3.6e6));
  bool print = false;
  app.add_flag("--contract", print, "print the contract as JSON and exit");
  log::add_level_option(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return usage_error(app, e, prog());
  }
  for (auto &r : remaps) {
    auto rule = parse_remap(r);
    if (!rule) {
      std::fprintf(stderr, "%s: %s\n", prog(), rule.message().c_str());
      return kBadInput;
    }
    o.remap.push_back(*rule);
  }
  if (!print)
    return run(o, std::move(contract), std::move(comp));
  if (auto st = instantiate(o, contract, *comp); !st) {
    std::fprintf(stderr, "%s: %s\n", prog(), st.message().c_str());
    return kBadInput;
  }
  std::printf("%s\n", contract_json(contract).c_str());
  return 0;
}

// The instance's contract: its name (--name, else the contract's as remapped), the members'
// declarations added, and every name resolved where it runs (./ expanded, --remap applied).
Status Runtime::instantiate(const RunOptions &o, Contract &k, Component &comp) {
  k.name = o.name.empty() ? remapped(k.name, o.remap) : o.name;
  comp.contract_.name = k.name;
  comp.remap_ = o.remap;
  if (auto st = complete_contract(comp.bindings_, k); !st)
    return st;
  for (auto *ports : {&k.inputs, &k.outputs})
    for (auto &p : *ports)
      p.name = comp.resolve(p.name);
  for (auto &c : k.children)
    c = comp.resolve(c);
  for (auto &a : k.actuators) {
    a.name = comp.resolve(a.name);
    for (auto &cmd : a.commands)
      cmd.var = comp.resolve(cmd.var);
  }
  return {};
}

int Runtime::run(const RunOptions &o, Contract contract, std::unique_ptr<Component> comp) {
  if (auto st = instantiate(o, contract, *comp); !st) {
    std::fprintf(stderr, "%s: %s\n", prog(), st.message().c_str());
    return kBadInput;
  }
  log::set_name(contract.name);
  // Signals go to a thread that unregisters us, which wakes whatever the main loop waits on.
  sigset_t mask;
  sigemptyset(&mask);
  sigaddset(&mask, SIGINT);
  sigaddset(&mask, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &mask, nullptr);
  std::signal(SIGPIPE, SIG_IGN); // a log reader gone: its writes fail, the component goes on
  Shutdown sd;
  sd.name = contract.name;
  std::thread sig([&sd, mask] { sd.on_signal(mask); });
  sig.detach();
  int rc = kOk;
  for (bool first = true;; first = false) {
    auto att = attach(o, contract.name, first, sd);
    if (!att) {
      if (!sd.stop)
        log::error("{}", att.message());
      rc = sd.stop ? kOk : kGone;
      break;
    }
    Blackboard bb = std::move(*att);
    log::attach(bb);
    rc = session(bb, *comp, contract, o, sd);
    log::detach();
    sd.detach(bb);
    if (rc != kGone || !o.reattach || sd.stop)
      break;
    log::warn("waiting for a new fbd on '{}' (--reattach)", bb.blackboard_name());
  }
  sd.finish();
  return rc;
}

// With --reattach after a loss: every 100 ms until a new fbd serves the name (or a signal).
Result<Blackboard> Runtime::attach(const RunOptions &o, const std::string &n, bool first,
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
int Runtime::session(Blackboard &bb, Component &comp, const Contract &contract, const RunOptions &o,
                     Shutdown &sd) {
  comp.bb_ = &bb;
  comp.contract_ = contract;
  comp.ports_.clear();
  comp.params_.clear();
  const std::string &n = contract.name;
  auto bad = [&](const Status &st) {
    log::error("{}", st.message());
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
    log::error("{}", gone_line(bb));
  return rc;
}

// The typed members get their handles (complete_contract() has matched every one already).
void Runtime::bind(Component &comp) {
  for (auto *b : comp.bindings_) {
    auto &list = b->kind() == detail::Binding::param ? comp.params_ : comp.ports_;
    std::string key =
        b->kind() == detail::Binding::param ? b->declared() : comp.resolve(b->declared());
    for (auto &[name, h] : list)
      if (name == key)
        b->h_ = h;
  }
}

// This tick's place among the components registered now and the links (fb/step_order.hpp): after
// every writer of what it reads. Published as Name/step_order.
int Runtime::step_order(Blackboard &bb, const Contract &k) {
  StepOrders so = step_table(bb, &k).orders;
  if (!so.cycle.empty()) {
    std::string names;
    for (auto &c : so.cycle)
      names += (names.empty() ? "" : ", ") + c;
    log::warn("step order: {} read what each other write (a cycle): declared orders used", names);
  }
  int o = so.order[k.name];
  if (auto h = bb.find(k.name + "/step_order"))
    (void)bb.write(*h, std::int64_t(o)); // for people and fbctl order; fbd gone: exit 4 next
  return o;
}

std::string Runtime::gone_line(Blackboard &bb) {
  auto st = bb.alive();
  return st ? "blackboard '" + bb.blackboard_name() + "' is gone" : st.message();
}

void Runtime::publish_contract(Blackboard &bb, const Contract &c) {
  std::string js = contract_json(c);
  auto h = bb.declare(c.name + "/contract", Type::blob);
  if (!h)
    return;
  auto l = bb.loan(*h, js.size());
  if (!l)
    return;
  std::memcpy(l->data().data(), js.data(), js.size());
  l->header().size = std::uint32_t(js.size());
  (void)bb.publish(std::move(*l)); // no chunk: fbctl info shows none, the rest runs
}

int run_component(int argc, char **argv, Contract contract, std::unique_ptr<Component> c) {
  return Runtime::run(argc, argv, std::move(contract), std::move(c));
}
int run_component(const RunOptions &o, Contract contract, std::unique_ptr<Component> c) {
  return Runtime::run(o, std::move(contract), std::move(c));
}

} // namespace fb
