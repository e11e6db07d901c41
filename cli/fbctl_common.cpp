#include "fbctl_common.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <set>

namespace fb::cli {
using json = nlohmann::json;

Context &ctx() {
  static Context c;
  return c;
}

[[noreturn]] void fail(const Error &e) {
  throw Fail{exit_status(e.code), e.message};
}

[[noreturn]] void fail(int code, const std::string &msg) {
  throw Fail{code, msg};
}

void check(const Status &s) {
  if (!s)
    fail(s.error());
}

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
    fail(1, "bad value '" + printable(s) + "' for " + what + ": expected " + expect);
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

std::string abridged(const Value &v, std::size_t n) {
  std::string s = v.index() == 0 ? "(unset)" : to_string(v);
  s = printable(s);
  return s.size() > n ? s.substr(0, n - 3) + "..." : s;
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
  std::cout << codec::dump(j, 2) << "\n";
}

// get's output, local or remote: bare values, --long with metadata, --json (one object for one
// name).
void print_samples(const std::vector<Sample> &ss, bool lng) {
  if (ctx().json) {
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

json comp_json(const ComponentInfo &c, const std::function<json(const char *)> &stat_of) {
  json j = codec::to_json(c);
  // Remote, stats are variables: `fbctl --remote get Name/stats/...`.
  auto stat = [&](const char *k) { return stat_of ? stat_of(k) : json(nullptr); };
  j["stats"] = {{"rate_hz", stat("rate_hz")},
                {"jitter_us_max", stat("jitter_us_max")},
                {"jitter_us_std", stat("jitter_us_std")},
                {"jitter_us_p99", stat("jitter_us_p99")},
                {"step_us_mean", stat("step_us_mean")},
                {"overruns", stat("overruns")},
                {"cpu_s", stat("cpu_s")},
                {"cpu_pct", stat("cpu_pct")},
                {"steps", stat("steps")},
                {"write_errors", stat("write_errors")}};
  return j;
}

// The components N holds (a component, or an operator when op), each drawn under PRE with its
// branch: ├─ for all but the last, └─ for the last, │ down the side of those that follow.
static void print_tree(const std::vector<ComponentInfo> &cs, const std::string &n, bool op,
                       const std::string &pre, std::set<std::string> &seen) {
  std::vector<const ComponentInfo *> kids;
  for (auto &c : cs)
    for (auto &h : c.holders)
      if (h.component != op && h.name == n) {
        kids.push_back(&c);
        break;
      }
  for (std::size_t i = 0; i < kids.size(); ++i) {
    const ComponentInfo &c = *kids[i];
    bool last = i + 1 == kids.size();
    std::printf("%s%s %s [%s, %.1f Hz]%s\n", pre.c_str(), last ? "└─" : "├─", c.name.c_str(),
                shown_state(c), c.freq_hz, c.holders.size() > 1 ? " (shared)" : "");
    if (seen.insert(c.name).second)
      print_tree(cs, c.name, false, pre + (last ? "   " : "│  "), seen);
  }
}

void show_tree(const std::vector<ComponentInfo> &cs) {
  if (ctx().json) {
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
    print_tree(cs, op, true, "", seen);
  }
  std::string idle;
  for (auto &c : cs)
    if (c.holders.empty())
      idle += " " + c.name + "[" + shown_state(c) + "]";
  if (!idle.empty())
    std::printf("not in the tree:%s\n", idle.c_str());
}

void print_watch_line(const Sample &s) {
  if (ctx().json)
    std::cout << codec::dump(sample_json(s)) << "\n";
  else
    std::printf("%s = %s  (seq %llu, %s)\n", s.name.c_str(), to_string(s.value).c_str(),
                (unsigned long long)s.seq, s.writer.c_str());
  std::fflush(stdout);
}

} // namespace fb::cli
