// fbctl's component verbs on shared memory: ps tree info (activate, deactivate and modulate are
// in local_target.cpp), and daemon.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "fb/step_order.hpp"
#include "fb/usage.hpp"
#include "fbctl_common.hpp"
#include "local.hpp"

namespace fb::cli {
using json = nlohmann::json;

namespace {
// With the component's rate and jitter figures, which are variables (Name/stats/*) here.
json local_comp_json(const ComponentInfo &c) {
  return comp_json(c, [&](const char *k) {
    auto s = bb().get(c.name + "/stats/" + k);
    return s && s->seq ? to_json(s->value) : json(nullptr);
  });
}
} // namespace

void cmd_ps() {
  auto comps = components(bb());
  auto procs = bb().processes();
  if (ctx().json) {
    json c = json::array(), p = json::array();
    for (auto &x : comps)
      c.push_back(local_comp_json(x));
    for (auto &x : procs)
      p.push_back({{"slot", x.slot}, {"pid", x.pid}, {"name", x.name}, {"state", x.state}});
    out_json({{"components", c}, {"processes", p}});
    return;
  }
  std::printf("%-16s %-12s %7s %9s %9s %9s %9s %5s %5s %-10s %s\n", "COMPONENT", "STATE", "PID",
              "FREQ", "ACTUAL", "JITTER99", "STEP", "CPU%", "WERR", "ACTUATORS", "HELD BY");
  for (auto &c : comps) {
    json j = local_comp_json(c);
    auto f = [&](const char *k) {
      return j["stats"][k].is_number() ? j["stats"][k].get<double>() : NAN;
    };
    std::string acts, held;
    for (auto &a : c.actuators)
      acts += (acts.empty() ? "" : ",") + a;
    for (auto &h : c.holders)
      held += (held.empty() ? "" : ",") + h.name + (h.component ? "" : "(op)");
    // The component's own figure over its last second of wall time (any clock mode).
    double cpu_pct = f("cpu_pct");
    // Only a component that is stepping has a rate: a hung, inactive or crashed one shows '-'
    // instead of the last figure it published.
    bool stepping = c.state == ComponentState::active && c.alive && !c.hung;
    auto fig = [&](double v, bool us) { // a rate in Hz, or microseconds in µs, ms or s
      char b[32];
      if (!stepping || !std::isfinite(v))
        return std::string("-");
      if (!us)
        std::snprintf(b, sizeof b, "%.1f", v);
      else if (v < 1000)
        std::snprintf(b, sizeof b, "%.0f µs", v);
      else if (v < 1e6)
        std::snprintf(b, sizeof b, "%.1f ms", v / 1e3);
      else
        std::snprintf(b, sizeof b, "%.2f s", v / 1e6);
      return std::string(b);
    };
    auto hz = [&](double v) { return stepping && std::isfinite(v) ? fig(v, false) + " Hz" : "-"; };
    std::string state = shown_state(c);
    // Writes that failed and the component did not handle (fb::Output::write): 0 is the norm.
    double werr = f("write_errors");
    char freq[32];
    std::snprintf(freq, sizeof freq, "%.1f Hz", c.freq_hz);
    // µs is two bytes, one column: printf pads by bytes, so those get one more.
    auto wide = [](const std::string &s) { return 9 + int(s.find("µ") != std::string::npos); };
    std::string jit = fig(f("jitter_us_p99"), true), step = fig(f("step_us_mean"), true);
    std::printf("%-16s %-12s %7d %9s %9s %*s %*s %5s %5.0f %-10s %s\n", c.name.c_str(),
                state.c_str(), c.pid, freq, hz(f("rate_hz")).c_str(), wide(jit), jit.c_str(),
                wide(step), step.c_str(), fig(cpu_pct, false).c_str(),
                std::isfinite(werr) ? werr : 0.0, acts.empty() ? "-" : acts.c_str(),
                held.empty() ? "-" : held.c_str());
  }
  std::printf("\n%-5s %7s %-20s %s\n", "SLOT", "PID", "PROCESS", "STATE");
  for (auto &p : procs)
    std::printf("%-5d %7d %-20s %s\n", p.slot, p.pid, p.name.c_str(), p.state.c_str());
}

void cmd_tree(bool watch) {
  if (!watch)
    return show_tree(components(bb()));
  surviving_fbd([] {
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
  });
}

// The step order as the contracts and links give it now, beside what each component published
// when it was activated (Name/step_order): a "*" marks one that would take another order now.
void cmd_order() {
  StepTable t = step_table(bb());
  json rows = json::array();
  for (auto &d : t.components) {
    auto pub = bb().get(d.name + "/step_order");
    json published = pub && pub->seq ? to_json(pub->value) : json(nullptr);
    rows.push_back({{"name", d.name},
                    {"order", t.orders.order[d.name]},
                    {"floor", d.floor},
                    {"published", published},
                    {"after", t.orders.after[d.name]}});
  }
  std::sort(rows.begin(), rows.end(), [](const json &a, const json &b) {
    return std::pair(a["order"].get<int>(), a["name"].get<std::string>()) <
           std::pair(b["order"].get<int>(), b["name"].get<std::string>());
  });
  if (ctx().json)
    return out_json({{"components", rows}, {"cycle", t.orders.cycle}});
  std::printf("%-20s %5s %9s  %s\n", "COMPONENT", "ORDER", "PUBLISHED",
              "AFTER (writes what it reads)");
  for (auto &r : rows) {
    std::string after;
    for (auto &a : r["after"])
      after += (after.empty() ? "" : ", ") + a.get<std::string>();
    std::string pub = r["published"].is_null() ? "-" : r["published"].dump();
    bool stale = !r["published"].is_null() && r["published"] != r["order"];
    std::printf("%-20s %5d %8s%s  %s\n", r["name"].get<std::string>().c_str(),
                r["order"].get<int>(), pub.c_str(), stale ? "*" : " ",
                after.empty() ? "-" : after.c_str());
  }
  if (!t.orders.cycle.empty())
    std::printf("cycle (declared orders used): %s\n", json(t.orders.cycle).dump().c_str());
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
  json params = codec::to_json(*c)["params"];
  for (auto &p : params) {
    auto cur = bb().get(name + "/param/" + p["name"].get<std::string>());
    if (contract.is_object())
      for (auto &cp : contract["params"])
        if (cp["name"] == p["name"])
          p["doc"] = cp.value("doc", "");
    p["value"] = cur ? to_json(cur->value) : json(nullptr);
  }
  if (ctx().json) {
    json j = local_comp_json(*c);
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
      std::vector<std::string> names{"freq"};
      for (auto &p : c->params)
        known += (known.empty() ? "" : ", ") + p.name, names.push_back(p.name);
      std::string hint = did_you_mean(k, names);
      fail(2, "component '" + comp + "' has no parameter '" + printable(k) + "'" +
                  (known.empty() ? "" : " (it has: " + known + ", freq)") + hint);
    }
    s.params.emplace_back(
        k, parse_as("parameter " + comp + "/" + k + " (" + type_name(t) + ")", v, t));
  }
  return s;
}

void cmd_daemon() {
  auto d = bb().daemon_info();
  json pools = json::array();
  for (auto &p : d.pools)
    pools.push_back({{"chunk_size", p.chunk_size}, {"count", p.count}, {"used", p.used}});
  auto up = bb().get("sys/uptime_s");
  double uptime = up && up->seq ? std::get<double>(up->value) : 0;
  if (ctx().json) {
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

} // namespace fb::cli
