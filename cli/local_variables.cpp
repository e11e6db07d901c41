// fbctl's variable verbs on shared memory: ls get set watch hz wait links dump load.
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fnmatch.h>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <optional>
#include <sys/stat.h>
#include <thread>
#include <unistd.h>
#include <utility>

#include "fb/privileged.hpp"
#include "fb/usage.hpp"
#include "fbctl_common.hpp"
#include "local.hpp"
#include "snapshot.hpp"

namespace fb::cli {
using json = nlohmann::json;
using namespace std::chrono_literals;

static std::optional<Blackboard> g_bb;

Blackboard &bb() {
  if (!g_bb) {
    auto r = Blackboard::attach(ctx().bb, "fbctl", AttachRole::operator_tool);
    if (!r)
      fail(r.error());
    g_bb.emplace(std::move(*r));
  }
  return *g_bb;
}

static void until_fbd_is_back(const std::string &why) {
  g_bb.reset();
  std::fprintf(stderr, "fbctl: %s; waiting for an fbd of '%s' to come back\n", why.c_str(),
               ctx().bb.c_str());
  static const std::atomic<bool> never{false}; // until Ctrl-C
  auto r = Blackboard::attach_when_up(ctx().bb, "fbctl", never, AttachRole::operator_tool);
  if (!r)
    fail(r.error());
  g_bb.emplace(std::move(*r));
  std::fprintf(stderr, "fbctl: fbd of '%s' is back\n", ctx().bb.c_str());
}

void surviving_fbd(const std::function<void()> &monitor) {
  for (;;) {
    try {
      monitor();
      return;
    } catch (const Fail &f) {
      if (f.code != exit_status(Errc::no_daemon))
        throw;
      until_fbd_is_back(f.msg);
    }
  }
}

void fail_name(const Error &e, const std::string &name) {
  if (e.code != Errc::not_found)
    fail(e);
  std::vector<std::string> names;
  for (auto &v : bb().list("*"))
    names.push_back(v.name);
  fail(Error{e.code, e.message + did_you_mean(name, names)});
}

void check_name(const Status &s, const std::string &name) {
  if (!s)
    fail_name(s.error(), name);
}

static std::string age(std::uint64_t stamp) {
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
  if (ctx().json) {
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
static void write_png(const std::string &name, const std::string &file) {
  std::string helper = self_dir() + "/fb-imgdump";
  std::string bbn = ctx().bb;
  execl(helper.c_str(), helper.c_str(), "-b", bbn.c_str(), name.c_str(), file.c_str(), nullptr);
  fail(1, "cannot run " + helper + ": " + std::strerror(errno));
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
      fail_name(s.error(), n);
    ss.push_back(*s);
  }
  print_samples(ss, lng);
}

void cmd_set(const std::string &name, const std::string &value, const std::string &type, bool force,
             bool declare) {
  if (auto st = validate_name(name); !st)
    fail(st.error());
  auto h = bb().find(name);
  if (!h && !declare)
    fail_name(Error{Errc::not_found, "no variable '" + name + "' on blackboard '" + ctx().bb +
                                         "' (set --declare creates it)"},
              name);
  if (!h && name.find("/param/") != std::string::npos &&
      component(bb(), name.substr(0, name.find('/'))))
    fail(3, "'" + name + "': a component's parameters are its contract's (fbctl info " +
                name.substr(0, name.find('/')) + " lists them); --declare makes none");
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
  check(Privileged::write_forced(bb(), *h, v));
  std::fprintf(stderr, "fbctl: forced write of '%s' (logged by fbd if an actuator held it)\n",
               name.c_str());
}

// Until count lines (0: for ever) or fbd's end (a Fail with exit 4, which cmd_watch outlives).
// again: on a restarted fbd, whose processes declare the names anew: wait for them.
static void watch_board(const std::vector<std::string> &names, double hz, int count, int &printed,
                        bool again) {
  std::vector<Handle> hs;
  std::vector<Subscription> subs;
  for (auto &n : names) {
    auto h = bb().find(n);
    while (!h && again && h.code() == Errc::not_found) {
      check(bb().alive());
      std::this_thread::sleep_for(std::chrono::milliseconds(100)); // a declaration has no event
      h = bb().find(n);
    }
    if (!h)
      fail_name(h.error(), n);
    hs.push_back(*h);
  }
  std::vector<std::uint64_t> last(hs.size(), UINT64_MAX);
  auto show = [&](std::size_t i) {
    auto s = bb().read(hs[i]);
    if (!s)
      fail(s.error());
    if (s->seq == last[i])
      return;
    last[i] = s->seq;
    print_watch_line(*s);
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

void cmd_watch(const std::vector<std::string> &names, double hz, int count) {
  int printed = 0;
  bool again = false;
  // A restarted fbd is a new blackboard of the same name: the watch goes on there.
  surviving_fbd([&] { watch_board(names, hz, count, printed, std::exchange(again, true)); });
}

void cmd_hz(const std::string &name, int window, double duration) {
  auto h = bb().find(name);
  if (!h)
    fail_name(h.error(), name);
  auto sub = bb().subscribe(*h);
  if (!sub)
    fail(sub.error());
  std::vector<double> periods;
  std::uint64_t prev = 0, writes = 0;
  auto t_end =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(std::int64_t(duration * 1000));
  auto print = [&] {
    if (periods.empty()) {
      if (!ctx().json)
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
    if (ctx().json)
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

namespace {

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

} // namespace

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
      if (ctx().json)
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
  if (!ctx().json)
    std::printf("loaded %zu values, %zu links\n", plan->values.size(), plan->links.size());
}

void cmd_links() {
  auto ls = bb().links();
  if (ctx().json) {
    json a = json::array();
    for (auto &l : ls)
      a.push_back({{"src", l.src}, {"dst", l.dst}, {"gain", l.gain}, {"offset", l.offset}});
    out_json(a);
    return;
  }
  for (auto &l : ls)
    std::printf("%s -> %s  (gain %s, offset %s)\n", l.src.c_str(), l.dst.c_str(),
                to_string(Value{l.gain}).c_str(), to_string(Value{l.offset}).c_str());
}

} // namespace fb::cli
