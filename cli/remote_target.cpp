// fbctl --remote: the verbs through fb-bridge over DDS (remote.hpp), no shared memory. What
// needs the blackboard itself (hz, wait, info, links, dump, load, daemon, get --out, tree
// --watch) says it is not available.
#include <cstdio>
#include <memory>

#include "fb/usage.hpp"
#include "fbctl_common.hpp"
#include "remote.hpp"
#include "target.hpp"

namespace fb::cli {
using json = nlohmann::json;

namespace {

remote::Client &rc() {
  static std::unique_ptr<remote::Client> c;
  if (!c) {
    dds::Options o;
    o.domain = ctx().domain;
    o.loopback = ctx().loopback;
    o.security = ctx().security;
    auto r = remote::Client::open(o, ctx().bb);
    if (!r)
      fail(r.error());
    c = std::move(*r);
  }
  return *c;
}

std::vector<std::pair<std::string, double>> remote_params(const std::vector<std::string> &kvs,
                                                          double freq) {
  std::vector<std::pair<std::string, double>> ps;
  if (freq > 0)
    ps.emplace_back("freq", freq);
  for (auto &kv : kvs) {
    auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0)
      fail(1, "bad setting '" + printable(kv) + "': expected PARAM=VALUE");
    std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
    double d;
    if (v == "true" || v == "false")
      d = v == "true";
    else if (!parse_double(v, d))
      fail(1, "bad value '" + printable(v) + "' for " + k + ": expected a number or true/false");
    if (k == "freq" && !(d > 0))
      fail(1, "bad value '" + printable(v) + "' for freq: expected a number of Hz > 0");
    ps.emplace_back(k, d);
  }
  return ps;
}

void remote_ls(const std::string &glob) {
  auto vs = rc().snapshot(glob.empty() ? "*" : glob);
  if (!vs)
    fail(vs.error());
  if (ctx().json) {
    json a = json::array();
    for (auto &v : *vs)
      a.push_back(sample_json(v));
    out_json(a);
    return;
  }
  // No AGE column: stamps are on the remote blackboard's clock.
  std::printf("%-34s %-7s %-40s %9s  %s\n", "NAME", "TYPE", "VALUE", "SEQ", "WRITER");
  for (auto &v : *vs)
    std::printf("%-34s %-7s %-40s %9llu  %s\n", v.name.c_str(), type_name(v.type),
                abridged(v.value).c_str(), (unsigned long long)v.seq,
                v.writer.empty() ? (v.seq ? "?" : "-") : v.writer.c_str());
}

void remote_get(const std::vector<std::string> &names, bool lng) {
  std::vector<Sample> ss;
  for (auto &n : names) {
    if (auto st = validate_name(n); !st)
      fail(st.error());
    auto vs = rc().snapshot(n);
    if (!vs)
      fail(vs.error());
    if (vs->empty())
      fail(2,
           "no variable '" + n + "' published by the fb-bridge of blackboard '" + ctx().bb + "'");
    ss.push_back(vs->front());
  }
  print_samples(ss, lng);
}

void remote_set(const std::string &name, const std::string &value, const std::string &type,
                bool declare) {
  if (auto st = validate_name(name); !st)
    fail(st.error());
  auto vs = rc().snapshot(name); // its type, if the bridge publishes it
  bool known = vs && !vs->empty();
  if (vs && !known && !declare) { // (a failed snapshot: the set below says why)
    std::vector<std::string> names;
    if (auto all = rc().snapshot("*"))
      for (auto &v : *all)
        names.push_back(v.name);
    fail(2, "no variable '" + printable(name) + "' published by the bridge of '" + ctx().bb + "'" +
                did_you_mean(name, names) + " (set --declare creates it)");
  }
  Type t;
  if (!type.empty()) {
    auto want = parse_type(type);
    if (!want)
      fail(want.error());
    t = *want;
  } else {
    t = known ? vs->front().type : infer(value);
  }
  if (t == Type::blob)
    fail(1, "blobs cannot be set from the command line");
  check(rc().set(name, parse_as("'" + name + "' (" + type_name(t) + ")", value, t)));
}

void remote_ps() {
  auto cs = rc().components();
  if (!cs)
    fail(cs.error());
  auto bs = rc().bridges();
  if (ctx().json) {
    json c = json::array(), b = json::array();
    for (auto &x : *cs)
      c.push_back(comp_json(x));
    for (auto &x : bs)
      b.push_back({{"origin", x.origin},
                   {"blackboard", x.blackboard},
                   {"host", x.host},
                   {"pid", x.pid},
                   {"alive", x.alive},
                   {"published", x.published},
                   {"received", x.received},
                   {"rejected", x.rejected},
                   {"allow_write", x.allow_write}});
    out_json({{"components", c}, {"bridges", b}});
    return;
  }
  std::printf("%-16s %-12s %7s %9s %-10s %s\n", "COMPONENT", "STATE", "PID", "FREQ", "ACTUATORS",
              "HELD BY");
  for (auto &c : *cs) {
    std::string acts, held;
    for (auto &a : c.actuators)
      acts += (acts.empty() ? "" : ",") + a;
    for (auto &h : c.holders)
      held += (held.empty() ? "" : ",") + h.name + (h.component ? "" : "(op)");
    std::printf("%-16s %-12s %7d %6.1f Hz %-10s %s\n", c.name.c_str(), state_name(c.state), c.pid,
                c.freq_hz, acts.empty() ? "-" : acts.c_str(), held.empty() ? "-" : held.c_str());
  }
  std::printf("\n%-40s %-16s %7s %-6s %9s %9s %9s\n", "BRIDGE", "BLACKBOARD", "PID", "STATE",
              "PUBLISHED", "RECEIVED", "REJECTED");
  for (auto &b : bs)
    std::printf("%-40s %-16s %7d %-6s %9llu %9llu %9llu\n", b.origin.c_str(), b.blackboard.c_str(),
                b.pid, b.alive ? "alive" : "lost", (unsigned long long)b.published,
                (unsigned long long)b.received, (unsigned long long)b.rejected);
}

void remote_watch(const std::vector<std::string> &names, int count) {
  int printed = 0;
  check(rc().watch(names, [&](const Sample &s) {
    print_watch_line(s);
    return count == 0 || ++printed < count;
  }));
}

[[noreturn]] void unavailable(const std::string &what) {
  fail(1, "'" + what +
              "' is not available with --remote (ls, get, watch, ps, tree, set, activate, "
              "deactivate, modulate, connect and disconnect are)");
}

class RemoteTarget : public Target {
public:
  void ls(const std::string &glob, bool) override { remote_ls(glob); }
  void get(const std::vector<std::string> &names, bool lng, const std::string &png) override {
    if (!png.empty())
      fail(1, "get --out is not available with --remote");
    remote_get(names, lng);
  }
  void set(const std::string &name, const std::string &value, const std::string &type, bool,
           bool declare) override {
    remote_set(name, value, type, declare);
  }
  void watch(const std::vector<std::string> &names, double, int count) override {
    remote_watch(names, count);
  }
  void remove(const std::string &, bool) override { unavailable("rm"); }
  void hz(const std::string &, int, double) override { unavailable("hz"); }
  void wait(const std::string &, const std::string &, double) override { unavailable("wait"); }
  void ps() override { remote_ps(); }
  void tree(bool watch) override {
    if (watch)
      fail(1, "tree --watch is not available with --remote");
    auto cs = rc().components();
    if (!cs)
      fail(cs.error());
    show_tree(*cs);
  }
  void info(const std::string &) override { unavailable("info"); }
  void activate(const std::string &comp, const std::vector<std::string> &kvs,
                double freq_hz) override {
    check(rc().activate(comp, remote_params(kvs, freq_hz)));
  }
  void deactivate(const std::string &comp, bool force) override {
    check(rc().deactivate(comp, force));
  }
  void modulate(const std::string &comp, const std::vector<std::string> &kvs) override {
    check(rc().modulate(comp, remote_params(kvs, 0)));
  }
  void connect(const std::string &src, const std::string &dst, double gain,
               double offset) override {
    check(rc().connect(src, dst, gain, offset));
  }
  void disconnect(const std::string &dst, bool force) override {
    check(rc().disconnect(dst, force));
  }
  void links() override { unavailable("links"); }
  void order() override { unavailable("order"); }
  void dump(const std::string &) override { unavailable("dump"); }
  void load(const std::string &) override { unavailable("load"); }
  void daemon() override { unavailable("daemon"); }
  void log(const std::string &, const std::string &, bool, int) override { unavailable("log"); }
};

} // namespace

std::unique_ptr<Target> remote_target() {
  return std::make_unique<RemoteTarget>();
}

} // namespace fb::cli
