// fbctl: see and steer a running followball system from the command line.
// Verb-first like ros2 and halcmd; --json on every read command; one-line errors on stderr.
// Exit status: 0 ok, 1 usage or malformed input, 2 not found, 3 refused, 4 no daemon,
// 5 timeout (wait).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fnmatch.h>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <sys/stat.h>
#include <thread>
#include <unistd.h>

#include "fb/activation.hpp"
#include "fb/blackboard.hpp"
#include "remote.hpp"
#include "snapshot.hpp"

using json = nlohmann::json;
using namespace fb;
using namespace std::chrono_literals;

namespace {

struct Fail {
  int code;
  std::string msg;
};

[[noreturn]] void fail(int code, const std::string &msg) {
  throw Fail{code, msg};
}
[[noreturn]] void fail(const Error &e) {
  throw Fail{exit_status(e.code), e.message};
}
void check(const Status &s) {
  if (!s)
    fail(s.error());
}

std::string g_bb;
bool g_json = false;
bool g_remote = false;

Blackboard &bb() {
  static std::optional<Blackboard> b;
  if (!b) {
    auto r = Blackboard::attach(g_bb, "fbctl");
    if (!r)
      fail(r.error());
    b.emplace(std::move(*r));
  }
  return *b;
}

std::string printable(const std::string &s) {
  std::string o;
  for (unsigned char c : s) {
    if (c >= 0x20 && c < 0x7f)
      o += char(c);
    else {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", c);
      o += b;
    }
  }
  return o;
}

// --- values -------------------------------------------------------------------------------

bool parse_double(const std::string &s, double &d) {
  if (s.empty())
    return false;
  const char *b = s.data(), *e = s.data() + s.size();
  if (*b == '+')
    ++b;
  auto r = std::from_chars(b, e, d);
  return r.ec == std::errc() && r.ptr == e && std::isfinite(d);
}
bool parse_int(const std::string &s, std::int64_t &i) {
  if (s.empty())
    return false;
  const char *b = s.data(), *e = s.data() + s.size();
  if (*b == '+')
    ++b;
  auto r = std::from_chars(b, e, i);
  return r.ec == std::errc() && r.ptr == e;
}

Value parse_as(const std::string &what, const std::string &s, Type t) {
  auto bad = [&](const char *expect) -> Value {
    fail(1, "bad value '" + printable(s.substr(0, 80)) + "' for " + what + ": expected " + expect);
  };
  switch (t) {
  case Type::boolean:
    if (s == "true" || s == "1")
      return true;
    if (s == "false" || s == "0")
      return false;
    return bad("true or false");
  case Type::int64: {
    std::int64_t i;
    if (!parse_int(s, i))
      return bad("an integer (64-bit)");
    return i;
  }
  case Type::float64: {
    double d;
    if (!parse_double(s, d))
      return bad("a finite number");
    return d;
  }
  case Type::string:
    if (s.size() > kMaxStringLen)
      return bad("a string of at most 255 bytes");
    return s;
  case Type::vector: {
    json j = json::parse(s, nullptr, false);
    if (!j.is_array() || j.size() > kMaxVectorLen)
      return bad("a JSON array of at most 64 numbers");
    std::vector<double> v;
    for (auto &e : j) {
      if (!e.is_number())
        return bad("a JSON array of at most 64 numbers");
      v.push_back(e.get<double>());
    }
    return v;
  }
  default:
    return bad("a settable type (not a blob)");
  }
}

Type infer(const std::string &s) {
  std::int64_t i;
  double d;
  if (s == "true" || s == "false")
    return Type::boolean;
  if (parse_int(s, i))
    return Type::int64;
  if (parse_double(s, d))
    return Type::float64;
  if (!s.empty() && s[0] == '[')
    return Type::vector;
  return Type::string;
}

json to_json(const Value &v) {
  switch (v.index()) {
  case 1:
    return std::get<bool>(v);
  case 2:
    return std::get<std::int64_t>(v);
  case 3: {
    double d = std::get<double>(v);
    return std::isfinite(d) ? json(d) : json(nullptr);
  }
  case 4:
    return std::get<std::string>(v);
  case 5:
    return std::get<std::vector<double>>(v);
  case 6:
    return json{{"blob_bytes", std::get<BlobRef>(v).size}};
  default:
    return nullptr;
  }
}

std::string abridged(const Value &v, std::size_t n = 40) {
  std::string s = v.index() == 0 ? "(unset)" : to_string(v);
  s = printable(s);
  return s.size() > n ? s.substr(0, n - 3) + "..." : s;
}

std::string age(std::uint64_t stamp) {
  if (!stamp)
    return "-";
  double a = double(bb().now_ns() - std::min(stamp, bb().now_ns())) / 1e9;
  char b[32];
  if (a < 1)
    std::snprintf(b, sizeof b, "%.0fms", a * 1000);
  else if (a < 120)
    std::snprintf(b, sizeof b, "%.1fs", a);
  else
    std::snprintf(b, sizeof b, "%.0fm", a / 60);
  return b;
}

json sample_json(const Sample &s) {
  return {{"name", s.name},
          {"type", type_name(s.type)},
          {"value", to_json(s.value)},
          {"seq", s.seq},
          {"stamp_ns", s.stamp_ns},
          {"writer", s.writer},
          {"writer_pid", s.writer_pid}};
}

void out_json(const json &j) {
  std::cout << j.dump(2) << "\n";
}

// --- commands -----------------------------------------------------------------------------

void cmd_ls(const std::string &glob, bool lng) {
  auto vars = bb().list(glob.empty() ? "*" : glob);
  std::map<std::string, double> rate;
  if (lng) { // rate: writes counted over a quarter second
    std::map<std::string, std::uint64_t> seq0;
    for (auto &v : vars)
      seq0[v.name] = v.seq;
    auto t0 = std::chrono::steady_clock::now();
    std::this_thread::sleep_for(250ms);
    double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    for (auto &v : bb().list(glob.empty() ? "*" : glob))
      rate[v.name] = double(v.seq - std::min(v.seq, seq0[v.name])) / dt;
  }
  if (g_json) {
    json a = json::array();
    for (auto &v : vars) {
      auto s = bb().get(v.name);
      json j = s ? sample_json(*s) : json{{"name", v.name}};
      if (!v.link_src.empty())
        j["link_src"] = v.link_src;
      if (lng)
        j["rate_hz"] = rate[v.name];
      a.push_back(j);
    }
    out_json(a);
    return;
  }
  std::printf("%-34s %-7s %-40s %7s %8s  %s\n", "NAME", "TYPE", "VALUE", "AGE", lng ? "RATE" : "",
              "WRITER");
  for (auto &v : vars) {
    auto s = bb().get(v.name);
    std::string val = s ? abridged(s->value) : "?";
    if (!v.link_src.empty())
      val = "<- " + v.link_src + " " + val;
    char r[16] = "";
    if (lng)
      std::snprintf(r, sizeof r, "%.1fHz", rate[v.name]);
    std::printf("%-34s %-7s %-40s %7s %8s  %s\n", v.name.c_str(), type_name(v.type),
                val.substr(0, 40).c_str(), age(v.stamp_ns).c_str(), r,
                v.writer.empty() ? (v.seq ? "?" : "-") : v.writer.c_str());
  }
}

// PNG writing lives in fb-imgdump (OpenCV): linking OpenCV here would triple fbctl's start-up time.
void write_png(const std::string &name, const std::string &file) {
  char buf[4096];
  ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  buf[n > 0 ? n : 0] = 0;
  std::string helper = std::string(buf).substr(0, std::string(buf).rfind('/')) + "/fb-imgdump";
  std::string bbn = g_bb;
  execl(helper.c_str(), helper.c_str(), "-b", bbn.c_str(), name.c_str(), file.c_str(), nullptr);
  fail(1, "cannot run " + helper + ": " + std::strerror(errno));
}

// get's output, local or remote: bare values, --long with metadata, --json (one object for one
// name).
void print_samples(const std::vector<Sample> &ss, bool lng) {
  if (g_json) {
    json a = json::array();
    for (auto &s : ss)
      a.push_back(sample_json(s));
    out_json(ss.size() == 1 ? a[0] : a);
    return;
  }
  for (auto &s : ss) {
    std::string v = s.value.index() == 0 ? "" : to_string(s.value);
    if (lng)
      std::printf("%s %s seq=%llu stamp_ns=%llu writer=%s(%d)\n", v.c_str(), type_name(s.type),
                  (unsigned long long)s.seq, (unsigned long long)s.stamp_ns, s.writer.c_str(),
                  s.writer_pid);
    else
      std::printf("%s\n", v.c_str());
  }
}

void cmd_get(const std::vector<std::string> &names, bool lng, const std::string &png) {
  if (!png.empty()) {
    if (names.size() != 1)
      fail(1, "get --out takes exactly one variable");
    write_png(names[0], png);
    return;
  }
  std::vector<Sample> ss;
  for (auto &n : names) {
    auto s = bb().get(n);
    if (!s)
      fail(s.error());
    ss.push_back(*s);
  }
  print_samples(ss, lng);
}

void cmd_set(const std::string &name, const std::string &value, const std::string &type,
             bool force) {
  if (auto st = validate_name(name); !st)
    fail(st.error());
  auto h = bb().find(name);
  Type t;
  if (h) {
    t = bb().type(*h).value();
    if (!type.empty()) {
      auto want = parse_type(type);
      if (!want)
        fail(want.error());
      if (*want != t)
        fail(1, "variable '" + name + "' is " + type_name(t) + ", not " + type_name(*want));
    }
  } else if (!type.empty()) {
    auto want = parse_type(type);
    if (!want)
      fail(want.error());
    t = *want;
  } else {
    t = infer(value);
  }
  if (t == Type::blob)
    fail(1, "blobs cannot be set from the command line");
  Value v = parse_as("'" + name + "' (" + type_name(t) + ")", value, t);
  if (!h) {
    auto d = bb().declare(name, t);
    if (!d)
      fail(d.error());
    h = d;
  }
  if (!force)
    return check(bb().write(*h, v));
  // An operator override of an actuator's holder: allowed, said here and logged by fbd.
  check(bb().write_forced(*h, v));
  std::fprintf(stderr, "fbctl: forced write of '%s' (logged by fbd if an actuator held it)\n",
               name.c_str());
}

void cmd_watch(const std::vector<std::string> &names, double hz, int count) {
  std::vector<Handle> hs;
  std::vector<Subscription> subs;
  for (auto &n : names) {
    auto h = bb().find(n);
    if (!h)
      fail(h.error());
    hs.push_back(*h);
  }
  int printed = 0;
  std::vector<std::uint64_t> last(hs.size(), UINT64_MAX);
  auto show = [&](std::size_t i) {
    auto s = bb().read(hs[i]);
    if (!s)
      fail(s.error());
    if (s->seq == last[i])
      return;
    last[i] = s->seq;
    if (g_json)
      std::cout << sample_json(*s).dump() << "\n";
    else
      std::printf("%s = %s  (seq %llu, %s)\n", s->name.c_str(), to_string(s->value).c_str(),
                  (unsigned long long)s->seq, s->writer.c_str());
    std::fflush(stdout);
    ++printed;
  };
  for (std::size_t i = 0; i < hs.size() && (count == 0 || printed < count); ++i)
    show(i);
  if (hs.size() == 1) {
    auto sub = bb().subscribe(hs[0], {Trigger::on_write, hz});
    if (!sub)
      fail(sub.error());
    while (count == 0 || printed < count) {
      auto w = sub->wait();
      if (!w)
        fail(w.error());
      show(0);
    }
    return;
  }
  // Several variables: one periodic look at the rate asked for (default 20 Hz).
  auto tick = bb().subscribe_periodic({hz > 0 ? hz : 20.0, false});
  if (!tick)
    fail(tick.error());
  while (count == 0 || printed < count) {
    auto w = tick->wait();
    if (!w)
      fail(w.error());
    for (std::size_t i = 0; i < hs.size() && (count == 0 || printed < count); ++i)
      show(i);
    tick->ack();
  }
}

void cmd_hz(const std::string &name, int window, double duration) {
  auto h = bb().find(name);
  if (!h)
    fail(h.error());
  auto sub = bb().subscribe(*h);
  if (!sub)
    fail(sub.error());
  std::vector<double> periods;
  std::uint64_t prev = 0, writes = 0;
  auto t_end =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(std::int64_t(duration * 1000));
  auto print = [&] {
    if (periods.empty()) {
      if (!g_json)
        std::printf("no writes yet\n");
      return;
    }
    double mean = 0, mn = 1e30, mx = 0, var = 0;
    for (double p : periods) {
      mean += p;
      mn = std::min(mn, p);
      mx = std::max(mx, p);
    }
    mean /= double(periods.size());
    for (double p : periods)
      var += (p - mean) * (p - mean);
    double sd = std::sqrt(var / double(periods.size()));
    if (g_json)
      std::cout << json{{"name", name},       {"rate_hz", 1 / mean}, {"period_min_s", mn},
                        {"period_max_s", mx}, {"period_std_s", sd},  {"window", periods.size()},
                        {"writes", writes}}
                       .dump()
                << "\n";
    else
      std::printf("%s: average rate %.3f Hz  min %.4fs max %.4fs std dev %.5fs window %zu\n",
                  name.c_str(), 1 / mean, mn, mx, sd, periods.size());
    std::fflush(stdout);
  };
  auto last_print = std::chrono::steady_clock::now();
  for (;;) {
    auto dl = duration > 0 ? Deadline(t_end) : after(1s);
    auto w = sub->wait(std::min(dl, after(1s)));
    if (!w)
      fail(w.error());
    if (*w) {
      // The writer's stamps give the periods (no wake-up jitter of ours in them).
      auto s = bb().read(*h).value();
      if (prev && s.stamp_ns > prev) {
        periods.push_back(double(s.stamp_ns - prev) / 1e9 / double(1 + sub->missed()));
        if (int(periods.size()) > window)
          periods.erase(periods.begin());
      }
      prev = s.stamp_ns;
      ++writes;
    }
    if (duration > 0 && std::chrono::steady_clock::now() >= t_end) {
      print();
      return;
    }
    if (duration <= 0 && std::chrono::steady_clock::now() - last_print >= 1s) {
      print();
      last_print = std::chrono::steady_clock::now();
    }
  }
}

struct Cond {
  std::string op;
  Value rhs;
};

Cond parse_cond(const std::string &e, Type t) {
  std::string s = e;
  s.erase(0, s.find_first_not_of(' '));
  if (s == "changed")
    return {"changed", {}};
  for (const char *op : {">=", "<=", "==", "!=", ">", "<"}) {
    if (s.rfind(op, 0) == 0) {
      std::string rest = s.substr(std::strlen(op));
      rest.erase(0, rest.find_first_not_of(' '));
      rest.erase(rest.find_last_not_of(' ') + 1);
      bool order = std::string(op) != "==" && std::string(op) != "!=";
      if (order && !(t == Type::int64 || t == Type::float64 || t == Type::boolean))
        fail(1, "condition '" + e + "': " + op + " needs a numeric variable, this one is " +
                    type_name(t));
      Value v = (t == Type::int64 || order) && t != Type::boolean
                    ? parse_as("condition '" + e + "'", rest, Type::float64)
                    : parse_as("condition '" + e + "'", rest, t);
      return {op, v};
    }
  }
  fail(1,
       "bad condition '" + e + "': expected 'changed' or OP VALUE with OP one of > >= < <= == !=");
}

double num(const Value &v) {
  if (auto *d = std::get_if<double>(&v))
    return *d;
  if (auto *i = std::get_if<std::int64_t>(&v))
    return double(*i);
  if (auto *b = std::get_if<bool>(&v))
    return *b ? 1 : 0;
  return NAN;
}

bool holds(const Cond &c, const Sample &s, std::uint64_t seq0) {
  if (c.op == "changed")
    return s.seq > seq0;
  if (s.seq == 0)
    return false;
  if (c.op == "==" || c.op == "!=") {
    bool eq = s.value.index() == c.rhs.index() ? to_string(s.value) == to_string(c.rhs)
                                               : num(s.value) == num(c.rhs);
    return (c.op == "==") == eq;
  }
  double a = num(s.value), b = num(c.rhs);
  if (c.op == ">")
    return a > b;
  if (c.op == ">=")
    return a >= b;
  if (c.op == "<")
    return a < b;
  return a <= b;
}

void cmd_wait(const std::string &name, const std::string &until, double timeout) {
  auto dl = timeout > 0 ? after(std::chrono::milliseconds(std::int64_t(timeout * 1000))) : kForever;
  std::optional<Handle> h;
  // The variable may not exist yet: wait for it to be declared (scripts start things in order).
  while (!h) {
    auto f = bb().find(name);
    if (f)
      h = *f;
    else if (f.code() != Errc::not_found)
      fail(f.error());
    else {
      if (std::chrono::steady_clock::now() >= dl)
        fail(5, "wait: no variable '" + name + "' before the timeout");
      std::this_thread::sleep_for(10ms);
    }
  }
  Type t = bb().type(*h).value();
  Cond c = parse_cond(until, t);
  std::uint64_t seq0 = bb().read(*h)->seq;
  for (;;) {
    auto s = bb().read(*h);
    if (!s)
      fail(s.error());
    if (holds(c, *s, seq0)) {
      if (g_json)
        out_json(sample_json(*s));
      else
        std::printf("%s\n", to_string(s->value).c_str());
      return;
    }
    auto w = bb().wait_for_change(name, s->seq, dl);
    if (!w) {
      if (w.code() == Errc::timeout)
        fail(5, "wait: '" + name + "' " + until + " did not hold before the timeout (value " +
                    abridged(s->value) + ")");
      fail(w.error());
    }
  }
}

// A hung component is still active in the registry; what an operator must see is that it hangs.
const char *shown_state(const ComponentInfo &c) {
  return c.hung ? "hung" : state_name(c.state);
}

json comp_json(const ComponentInfo &c) {
  json h = json::array(), p = json::array();
  for (auto &x : c.holders)
    h.push_back({{"name", x.name}, {"component", x.component}});
  json j = {{"name", c.name},
            {"state", state_name(c.state)},
            {"pid", c.pid},
            {"alive", c.alive},
            {"hung", c.hung},
            {"freq_hz", c.freq_hz},
            {"actuators", c.actuators},
            {"holders", h},
            {"activations", c.activations}};
  auto stat = [&](const char *k) {
    if (g_remote)
      return json(nullptr); // stats are variables: `fbctl --remote get Name/stats/...`
    auto s = bb().get(c.name + "/stats/" + k);
    return s && s->seq ? to_json(s->value) : json(nullptr);
  };
  j["stats"] = {{"rate_hz", stat("rate_hz")},
                {"jitter_us_max", stat("jitter_us_max")},
                {"jitter_us_std", stat("jitter_us_std")},
                {"step_us_mean", stat("step_us_mean")},
                {"overruns", stat("overruns")},
                {"cpu_s", stat("cpu_s")},
                {"steps", stat("steps")}};
  return j;
}

void cmd_ps() {
  auto comps = components(bb());
  auto procs = bb().processes();
  if (g_json) {
    json c = json::array(), p = json::array();
    for (auto &x : comps)
      c.push_back(comp_json(x));
    for (auto &x : procs)
      p.push_back({{"slot", x.slot}, {"pid", x.pid}, {"name", x.name}, {"state", x.state}});
    out_json({{"components", c}, {"processes", p}});
    return;
  }
  std::printf("%-16s %-12s %7s %8s %8s %9s %9s %6s %-10s %s\n", "COMPONENT", "STATE", "PID", "FREQ",
              "ACTUAL", "JITTER99", "STEP", "CPU%", "ACTUATORS", "HELD BY");
  for (auto &c : comps) {
    json j = comp_json(c);
    auto f = [&](const char *k) {
      return j["stats"][k].is_number() ? j["stats"][k].get<double>() : NAN;
    };
    std::string acts, held;
    for (auto &a : c.actuators)
      acts += (acts.empty() ? "" : ",") + a;
    for (auto &h : c.holders)
      held += (held.empty() ? "" : ",") + h.name + (h.component ? "" : "(op)");
    double cpu = f("cpu_s");
    auto up = bb().get("sys/uptime_s");
    double cpu_pct = NAN;
    if (up && std::isfinite(cpu)) {
      for (auto &p : procs)
        if (p.pid == c.pid && p.state == "alive") {
          double alive_s = double(bb().now_ns() - std::min(p.attach_ns, bb().now_ns())) / 1e9;
          if (bb().clock_mode() == ClockMode::wall && alive_s > 0)
            cpu_pct = 100 * cpu / alive_s;
        }
    }
    // Only a component that is stepping has a rate: a hung, inactive or crashed one shows '-'
    // instead of the last figure it published.
    bool stepping = c.state == ComponentState::active && c.alive && !c.hung;
    auto fig = [&](double v, const char *unit) {
      char b[32];
      if (!stepping || !std::isfinite(v))
        return std::string("-");
      std::snprintf(b, sizeof b, "%.1f%s", v, unit);
      return std::string(b);
    };
    std::string state = shown_state(c);
    std::printf("%-16s %-12s %7d %7.1fH %8s %9s %9s %6.1f %-10s %s\n", c.name.c_str(),
                state.c_str(), c.pid, c.freq_hz, fig(f("rate_hz"), "H").c_str(),
                fig(f("jitter_us_max"), "u").c_str(), fig(f("step_us_mean"), "u").c_str(), cpu_pct,
                acts.empty() ? "-" : acts.c_str(), held.empty() ? "-" : held.c_str());
  }
  std::printf("\n%-5s %7s %-20s %s\n", "SLOT", "PID", "PROCESS", "STATE");
  for (auto &p : procs)
    std::printf("%-5d %7d %-20s %s\n", p.slot, p.pid, p.name.c_str(), p.state.c_str());
}

void print_tree(const std::vector<ComponentInfo> &cs, const std::string &n, const std::string &pre,
                std::set<std::string> &seen) {
  for (auto &c : cs) {
    bool child = false;
    for (auto &h : c.holders)
      child |= h.component && h.name == n;
    if (!child)
      continue;
    std::printf("%s└─ %s [%s, %.1f Hz]%s\n", pre.c_str(), c.name.c_str(), shown_state(c), c.freq_hz,
                c.holders.size() > 1 ? " (shared)" : "");
    if (seen.insert(c.name).second)
      print_tree(cs, c.name, pre + "   ", seen);
  }
}

void show_tree(const std::vector<ComponentInfo> &cs) {
  if (g_json) {
    json a = json::array();
    for (auto &c : cs)
      a.push_back(comp_json(c));
    out_json(a);
    return;
  }
  std::set<std::string> ops;
  for (auto &c : cs)
    for (auto &h : c.holders)
      if (!h.component)
        ops.insert(h.name);
  std::set<std::string> seen;
  for (auto &op : ops) {
    std::printf("%s (operator)\n", op.c_str());
    for (auto &c : cs) {
      bool held = false;
      for (auto &h : c.holders)
        held |= !h.component && h.name == op;
      if (!held)
        continue;
      std::printf("└─ %s [%s, %.1f Hz]\n", c.name.c_str(), shown_state(c), c.freq_hz);
      if (seen.insert(c.name).second)
        print_tree(cs, c.name, "   ", seen);
    }
  }
  std::string idle;
  for (auto &c : cs)
    if (c.holders.empty())
      idle += " " + c.name + "[" + shown_state(c) + "]";
  if (!idle.empty())
    std::printf("not in the tree:%s\n", idle.c_str());
}

void cmd_tree(bool watch) {
  if (!watch)
    return show_tree(components(bb()));
  auto tick = bb().subscribe_periodic({2.0, false});
  if (!tick)
    fail(tick.error());
  for (;;) {
    std::printf("\033[H\033[2J");
    show_tree(components(bb()));
    std::fflush(stdout);
    auto w = tick->wait();
    if (!w)
      fail(w.error());
    tick->ack();
  }
}

void cmd_info(const std::string &name) {
  auto c = component(bb(), name);
  if (!c)
    fail(c.error());
  json contract;
  if (auto h = bb().find(name + "/contract")) {
    if (auto v = bb().view(*h)) {
      std::string js(reinterpret_cast<const char *>(v->data().data()), v->data().size());
      contract = json::parse(js, nullptr, false);
    }
  }
  json params = json::array();
  for (auto &p : c->params) {
    auto cur = bb().get(name + "/param/" + p.name);
    std::string doc;
    if (contract.is_object())
      for (auto &cp : contract["params"])
        if (cp["name"] == p.name)
          doc = cp.value("doc", "");
    params.push_back({{"name", p.name},
                      {"type", type_name(p.type)},
                      {"default", p.def},
                      {"min", p.min},
                      {"max", p.max},
                      {"doc", doc},
                      {"value", cur ? to_json(cur->value) : json(nullptr)}});
  }
  if (g_json) {
    json j = comp_json(*c);
    j["params"] = params;
    j["contract"] = contract;
    out_json(j);
    return;
  }
  std::printf("%s — %s\n", name.c_str(),
              contract.is_object() ? contract.value("doc", "").c_str() : "");
  std::printf("  state %s, pid %d, freq %.2f Hz (default %s), order %s\n", state_name(c->state),
              c->pid, c->freq_hz, contract.is_object() ? contract["freq_hz"].dump().c_str() : "?",
              contract.is_object() ? contract["order"].dump().c_str() : "?");
  std::string acts;
  for (auto &a : c->actuators)
    acts += " " + a;
  std::printf("  actuators:%s\n", acts.empty() ? " none" : acts.c_str());
  for (const char *k : {"inputs", "outputs"}) {
    std::printf("  %s:\n", k);
    if (contract.is_object())
      for (auto &p : contract[k]) {
        std::string range =
            p.contains("min") ? " [" + p["min"].dump() + ", " + p["max"].dump() + "]" : "";
        std::printf("    %-28s %-7s %s%s\n", p.value("name", "").c_str(),
                    p.value("type", "").c_str(), p.value("doc", "").c_str(), range.c_str());
      }
  }
  std::printf("  parameters:\n");
  for (auto &p : params)
    std::printf("    %-16s %-7s = %-10s default %s, range [%s, %s]  %s\n",
                p["name"].get<std::string>().c_str(), p["type"].get<std::string>().c_str(),
                p["value"].dump().c_str(), p["default"].dump().c_str(), p["min"].dump().c_str(),
                p["max"].dump().c_str(), p["doc"].get<std::string>().c_str());
  if (contract.is_object() && !contract["children"].empty())
    std::printf("  may activate: %s\n", contract["children"].dump().c_str());
}

// An explicit --freq or --period must be positive: 0 would silently mean "keep".
void check_rate(bool has_freq, double freq, bool has_period, double period) {
  if (has_freq && !(freq > 0))
    fail(1, "bad --freq '" + to_string(Value{freq}) + "': expected Hz > 0");
  if (has_period && !(period > 0))
    fail(1, "bad --period '" + to_string(Value{period}) + "': expected milliseconds > 0");
}

Settings parse_settings(const std::string &comp, const std::vector<std::string> &kvs, double freq) {
  Settings s;
  s.freq_hz = freq;
  auto c = component(bb(), comp);
  if (!c)
    fail(c.error());
  for (auto &kv : kvs) {
    auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0)
      fail(1, "bad setting '" + printable(kv) + "': expected PARAM=VALUE");
    std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
    if (k == "freq") {
      double f;
      if (!parse_double(v, f) || !(f > 0))
        fail(1, "bad value '" + printable(v) + "' for freq: expected a number of Hz > 0");
      s.freq_hz = f;
      continue;
    }
    Type t = Type::none;
    for (auto &p : c->params)
      if (p.name == k)
        t = p.type;
    if (t == Type::none) {
      std::string known;
      for (auto &p : c->params)
        known += (known.empty() ? "" : ", ") + p.name;
      fail(2, "component '" + comp + "' has no parameter '" + printable(k) + "'" +
                  (known.empty() ? "" : " (it has: " + known + ", freq)"));
    }
    s.params.emplace_back(
        k, parse_as("parameter " + comp + "/" + k + " (" + type_name(t) + ")", v, t));
  }
  return s;
}

void cmd_dump(const std::string &glob) {
  json vars = json::object(), params = json::object();
  for (auto &v : bb().list(glob.empty() ? "*" : glob)) {
    if (v.name.rfind("sys/", 0) == 0 || v.type == Type::blob || v.seq == 0 || !v.link_src.empty())
      continue;
    if (v.name.find("/stats/") != std::string::npos ||
        (v.name.size() > 6 && v.name.substr(v.name.size() - 6) == "/state"))
      continue;
    auto s = bb().get(v.name);
    if (!s)
      continue;
    json e = {{"type", type_name(v.type)}, {"value", to_json(s->value)}};
    (v.name.find("/param/") != std::string::npos ? params : vars)[v.name] = e;
  }
  json links = json::array();
  // Only the links into what the glob selects: a dump of 'Head/*' is a snapshot of Head.
  for (auto &l : bb().links())
    if (fnmatch((glob.empty() ? "*" : glob).c_str(), l.dst.c_str(), 0) == 0)
      links.push_back({{"src", l.src}, {"dst", l.dst}, {"gain", l.gain}, {"offset", l.offset}});
  out_json({{"blackboard", bb().blackboard_name()},
            {"params", params},
            {"variables", vars},
            {"links", links}});
}

void cmd_load(const std::string &file) {
  struct stat sb {};
  if (stat(file.c_str(), &sb) != 0 || !S_ISREG(sb.st_mode))
    fail(1, "cannot read '" + file +
                "': " + (errno == ENOENT ? "no such file" : "not a regular file"));
  std::ifstream f(file);
  if (!f)
    fail(1, "cannot read '" + file + "'");
  json j = json::parse(f, nullptr, false);
  // All or nothing: the whole file is checked before anything changes (cli/snapshot.cpp).
  Result<cli::LoadPlan> plan = Error{Errc::invalid_argument, ""};
  try {
    plan = cli::plan_load(bb(), j, file);
  } catch (const json::exception &e) {
    fail(1, "'" + file + "': " + e.what());
  }
  if (!plan)
    fail(plan.error());
  check(cli::apply_load(bb(), *plan));
  if (!g_json)
    std::printf("loaded %zu values, %zu links\n", plan->values.size(), plan->links.size());
}

void cmd_daemon() {
  auto d = bb().daemon_info();
  json pools = json::array();
  for (auto &p : d.pools)
    pools.push_back({{"chunk_size", p.chunk_size}, {"count", p.count}, {"used", p.used}});
  auto up = bb().get("sys/uptime_s");
  double uptime = up && up->seq ? std::get<double>(up->value) : 0;
  if (g_json) {
    out_json({{"name", d.name},
              {"pid", d.pid},
              {"layout_version", d.layout_version},
              {"segment_bytes", d.segment_bytes},
              {"capacity", d.capacity},
              {"used", d.used},
              {"pools", pools},
              {"clock", d.clock == ClockMode::wall ? "wall" : "external"},
              {"now_ns", d.now_ns},
              {"uptime_s", uptime},
              {"deaths", d.deaths},
              {"subscriptions", d.subscriptions},
              {"links", d.links},
              {"processes", d.processes}});
    return;
  }
  std::printf("blackboard %s: fbd pid %d, layout v%u, segment %.1f MiB\n", d.name.c_str(), d.pid,
              d.layout_version, double(d.segment_bytes) / 1048576.0);
  std::printf("variables %u / %u, subscriptions %u, links %u, processes %u, deaths %llu\n", d.used,
              d.capacity, d.subscriptions, d.links, d.processes, (unsigned long long)d.deaths);
  for (auto &p : d.pools)
    std::printf("pool %llu B x %u: %u in use\n", (unsigned long long)p.chunk_size, p.count, p.used);
  std::printf("clock %s at %.3f s, uptime %.1f s\n",
              d.clock == ClockMode::wall ? "wall" : "external", double(d.now_ns) / 1e9, uptime);
}

} // namespace

// --- fbctl --remote: the same verbs through fb-bridge over DDS --------------------------------

fb::dds::Options g_dds;

remote::Client &rc() {
  static std::unique_ptr<remote::Client> c;
  if (!c) {
    auto r = remote::Client::open(g_dds, g_bb);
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
  if (g_json) {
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
      fail(2, "no variable '" + n + "' published by the fb-bridge of blackboard '" + g_bb + "'");
    ss.push_back(vs->front());
  }
  print_samples(ss, lng);
}

void remote_set(const std::string &name, const std::string &value, const std::string &type) {
  if (auto st = validate_name(name); !st)
    fail(st.error());
  Type t;
  if (!type.empty()) {
    auto want = parse_type(type);
    if (!want)
      fail(want.error());
    t = *want;
  } else {
    auto vs = rc().snapshot(name); // its type, if the bridge publishes it
    t = vs && !vs->empty() ? vs->front().type : infer(value);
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
  if (g_json) {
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
  std::printf("%-16s %-12s %7s %8s %-10s %s\n", "COMPONENT", "STATE", "PID", "FREQ", "ACTUATORS",
              "HELD BY");
  for (auto &c : *cs) {
    std::string acts, held;
    for (auto &a : c.actuators)
      acts += (acts.empty() ? "" : ",") + a;
    for (auto &h : c.holders)
      held += (held.empty() ? "" : ",") + h.name + (h.component ? "" : "(op)");
    std::printf("%-16s %-12s %7d %7.1fH %-10s %s\n", c.name.c_str(), state_name(c.state), c.pid,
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
    if (g_json)
      std::cout << sample_json(s).dump() << "\n";
    else
      std::printf("%s = %s  (seq %llu, %s)\n", s.name.c_str(), to_string(s.value).c_str(),
                  (unsigned long long)s.seq, s.writer.c_str());
    std::fflush(stdout);
    return count == 0 || ++printed < count;
  }));
}

int main(int argc, char **argv) {
  CLI::App app{"fbctl: see and steer a running followball system.\n"
               "Exit status: 0 ok, 1 usage or malformed input, 2 not found, 3 refused, 4 no "
               "daemon, 5 timeout."};
  app.require_subcommand(1);
  g_bb = Blackboard::default_name();
  app.add_option("-b,--blackboard", g_bb, "blackboard name (default $FB_BLACKBOARD or 'default')");
  app.add_flag("--remote", g_remote,
               "through fb-bridge over DDS, no shared memory (ls get watch ps tree set activate "
               "deactivate modulate connect disconnect)");
  app.add_option("--domain", g_dds.domain, "DDS domain id (with --remote)")
      ->check(CLI::Range(0, 230));
  app.add_flag("--loopback", g_dds.loopback,
               "the shipped loopback DDS configuration (with --remote)");
  auto json_flag = [&](CLI::App *c) { c->add_flag("--json", g_json, "machine-readable output"); };

  std::string glob, type, until, out, src, dst, file, comp;
  std::vector<std::string> names, kvs;
  bool lng = false, watch = false;
  double hz = 0, timeout = 0, freq = 0, period = 0, gain = 1, offset = 0, duration = 0;
  int count = 0, window = 100;
  std::string value, one;

  auto *ls = app.add_subcommand("ls", "list variables: type, value, age, writer");
  ls->add_option("GLOB", glob, "name pattern, e.g. 'BallPerception/*'");
  ls->add_flag("-l,--long", lng, "also measure each variable's write rate (0.25 s)");
  json_flag(ls);
  auto *get = app.add_subcommand("get", "print values, one line per name");
  get->add_option("NAME", names, "variables")->required();
  get->add_flag("-l,--long", lng, "add type, seq, stamp and writer");
  get->add_option("--out", out, "write an image blob as PNG to this file");
  json_flag(get);
  auto *set = app.add_subcommand("set", "write a variable (declared with the value's type if new)");
  set->add_option("NAME", one, "variable")->required();
  set->add_option("VALUE", value, "value; vectors as a JSON array")->required();
  set->add_option("--type", type, "bool, int, double, string or vector");
  bool force = false;
  set->add_flag("--force", force,
                "write an actuator's command although a component holds it (logged by fbd)");
  auto *wat = app.add_subcommand("watch", "print on change");
  wat->add_option("NAME", names, "variables")->required();
  wat->add_option("--hz", hz, "at most this many lines per second");
  wat->add_option("--count", count, "stop after this many lines");
  json_flag(wat);
  auto *hzc = app.add_subcommand("hz", "rate and period statistics of a variable's writes");
  hzc->add_option("NAME", one, "variable")->required();
  hzc->add_option("--window", window, "periods in the window")->check(CLI::Range(2, 100000));
  hzc->add_option("--duration", duration, "measure this long, print once, exit");
  json_flag(hzc);
  auto *wai = app.add_subcommand("wait", "block until a condition holds (for scripts)");
  wai->add_option("NAME", one, "variable")->required();
  wai->add_option("--until", until, "'changed', or OP VALUE with OP in > >= < <= == !=")
      ->required();
  wai->add_option("--timeout", timeout, "seconds; exit 5 when it passes");
  json_flag(wai);
  auto *ps = app.add_subcommand("ps", "components and processes: state, rates, jitter, actuators");
  json_flag(ps);
  auto *tree = app.add_subcommand("tree", "the activation tree: who activated whom");
  tree->add_flag("--watch", watch, "redraw twice a second");
  json_flag(tree);
  auto *info = app.add_subcommand("info", "a component's contract and current parameters");
  info->add_option("COMPONENT", comp)->required();
  json_flag(info);
  auto *act = app.add_subcommand("activate", "activate a component (held by the operator 'fbctl')");
  act->add_option("COMPONENT", comp)->required();
  auto *fo = act->add_option("--freq", freq, "step frequency, Hz");
  auto *po = act->add_option("--period", period, "step period, ms")->excludes(fo);
  act->add_option("PARAM=VALUE", kvs, "parameters");
  auto *dea = app.add_subcommand("deactivate", "deactivate a component (and what only it holds)");
  dea->add_option("COMPONENT", comp)->required();
  auto *mod = app.add_subcommand("modulate", "change parameters (freq included) of a component");
  mod->add_option("COMPONENT", comp)->required();
  mod->add_option("PARAM=VALUE", kvs, "parameters")->required();
  auto *con = app.add_subcommand("connect", "make reads of DST return gain*SRC+offset");
  con->add_option("SRC", src)->required();
  con->add_option("DST", dst)->required();
  con->add_option("--gain", gain);
  con->add_option("--offset", offset);
  auto *dis = app.add_subcommand("disconnect", "remove DST's link");
  dis->add_option("DST", dst)->required();
  auto *lnk = app.add_subcommand("links", "list links");
  json_flag(lnk);
  auto *dmp = app.add_subcommand("dump", "parameters, variables and links as JSON (to a file)");
  dmp->add_option("GLOB", glob);
  auto *lod = app.add_subcommand("load", "load a dump: all or nothing");
  lod->add_option("FILE", file)->required();
  auto *dae = app.add_subcommand("daemon", "the blackboard: capacity, use, pools, clock, uptime");
  json_flag(dae);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    if (e.get_exit_code() == 0)
      return app.exit(e); // --help
    // One line, naming the bad token as CLI11 does, instead of its two.
    std::string what = e.what();
    for (int i = 1; i < argc && what.find("subcommand is required") != std::string::npos; ++i) {
      std::string a = argv[i]; // name the word that is not a command, if that is the trouble
      if (a == "-b" || a == "--blackboard" || a == "--domain")
        ++i;
      if (a.empty() || a[0] == '-')
        continue;
      bool known = false;
      for (auto *sc : app.get_subcommands({}))
        known |= sc->get_name() == a;
      if (!known)
        what = "unknown command '" + a + "'";
      break;
    }
    std::fprintf(stderr, "fbctl: %s (see fbctl --help)\n", what.c_str());
    return 1;
  }
  try {
    if (g_remote) {
      if (ls->parsed())
        remote_ls(glob);
      else if (get->parsed()) {
        if (!out.empty())
          fail(1, "get --out is not available with --remote");
        remote_get(names, lng);
      } else if (set->parsed())
        remote_set(one, value, type);
      else if (wat->parsed())
        remote_watch(names, count);
      else if (ps->parsed())
        remote_ps();
      else if (tree->parsed()) {
        if (watch)
          fail(1, "tree --watch is not available with --remote");
        auto cs = rc().components();
        if (!cs)
          fail(cs.error());
        show_tree(*cs);
      } else if (act->parsed()) {
        check_rate(fo->count() > 0, freq, po->count() > 0, period);
        check(rc().activate(comp, remote_params(kvs, period > 0 ? 1000.0 / period : freq)));
      } else if (dea->parsed())
        check(rc().deactivate(comp));
      else if (mod->parsed())
        check(rc().modulate(comp, remote_params(kvs, 0)));
      else if (con->parsed())
        check(rc().connect(src, dst, gain, offset));
      else if (dis->parsed())
        check(rc().disconnect(dst));
      else {
        for (auto *sc : app.get_subcommands())
          fail(1, "'" + sc->get_name() +
                      "' is not available with --remote (ls, get, watch, ps, tree, set, "
                      "activate, deactivate, modulate, connect and disconnect are)");
      }
      return 0;
    }
    if (ls->parsed())
      cmd_ls(glob, lng);
    else if (get->parsed())
      cmd_get(names, lng, out);
    else if (set->parsed())
      cmd_set(one, value, type, force);
    else if (wat->parsed())
      cmd_watch(names, hz, count);
    else if (hzc->parsed())
      cmd_hz(one, window, duration);
    else if (wai->parsed())
      cmd_wait(one, until, timeout);
    else if (ps->parsed())
      cmd_ps();
    else if (tree->parsed())
      cmd_tree(watch);
    else if (info->parsed())
      cmd_info(comp);
    else if (act->parsed()) {
      check_rate(fo->count() > 0, freq, po->count() > 0, period);
      Settings s = parse_settings(comp, kvs, period > 0 ? 1000.0 / period : freq);
      check(activate(bb(), comp, "fbctl", true, s));
    } else if (dea->parsed()) {
      auto c = component(bb(), comp);
      if (!c)
        fail(c.error());
      check(deactivate(bb(), comp, "fbctl", true));
    } else if (mod->parsed()) {
      check(modulate(bb(), comp, parse_settings(comp, kvs, 0)));
    } else if (con->parsed()) {
      check(bb().connect(src, dst, gain, offset));
    } else if (dis->parsed()) {
      check(bb().disconnect(dst));
    } else if (lnk->parsed()) {
      auto ls2 = bb().links();
      if (g_json) {
        json a = json::array();
        for (auto &l : ls2)
          a.push_back({{"src", l.src}, {"dst", l.dst}, {"gain", l.gain}, {"offset", l.offset}});
        out_json(a);
      } else {
        for (auto &l : ls2)
          std::printf("%s -> %s  (gain %s, offset %s)\n", l.src.c_str(), l.dst.c_str(),
                      to_string(Value{l.gain}).c_str(), to_string(Value{l.offset}).c_str());
      }
    } else if (dmp->parsed())
      cmd_dump(glob);
    else if (lod->parsed())
      cmd_load(file);
    else if (dae->parsed())
      cmd_daemon();
  } catch (const Fail &f) {
    std::fprintf(stderr, "fbctl: %s\n", f.msg.c_str());
    return f.code;
  }
  return 0;
}
