// Steering from a browser or a Foxglove client: the same calls and messages as fbctl (activate,
// deactivate, modulate range-checked by the core, connect, disconnect, set), each only if
// --allow-write names it; every refusal is a reply with its reason.
#include <fnmatch.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "components.hpp"
#include "fb/activation.hpp"
#include "fb/codec/json.hpp"

namespace fb::web {

using json = nlohmann::json;

namespace {

constexpr const char *kOperator = "fb-web"; // whose operator hold an activation is

Reply reply(const Status &st) {
  return {bool(st), exit_status(st.code()), st ? "ok" : st.message()};
}

Reply bad(const std::string &m) {
  return {false, 1, m};
}

Reply settings(Blackboard &bb, const std::string &comp, const json &params, Settings &s) {
  auto c = component(bb, comp);
  if (!c)
    return reply(c.status());
  if (params.is_null())
    return {true, 0, "ok"};
  if (!params.is_object())
    return bad("bad params " + params.dump() + ": expected an object {PARAM: VALUE}");
  for (auto &[k, v] : params.items()) {
    if (k == "freq") {
      if (!v.is_number() || !(v.get<double>() > 0))
        return bad("bad value " + v.dump() + " for freq: expected a number of Hz > 0");
      s.freq_hz = v.get<double>();
      continue;
    }
    const ParamSpec *spec = nullptr;
    std::string known;
    for (auto &p : c->params) {
      known += (known.empty() ? "" : ", ") + p.name;
      if (p.name == k)
        spec = &p;
    }
    if (!spec)
      return {false, 2,
              "component '" + comp + "' has no parameter '" + k + "'" +
                  (known.empty() ? "" : " (it has: " + known + ", freq)")};
    auto val = codec::from_json(v, spec->type,
                                "parameter " + comp + "/" + k + " (" + type_name(spec->type) + ")");
    if (!val)
      return bad(val.message());
    s.params.emplace_back(k, std::move(*val));
  }
  return {true, 0, "ok"};
}

Reply set_var(Blackboard &bb, const std::string &name, const json &value) {
  if (name.rfind("sys/", 0) == 0 || name.rfind("Bridge/", 0) == 0)
    return {false, 3, "'" + name + "' belongs to fbd or the blackboard's bridge"};
  auto h = bb.find(name);
  if (!h)
    return reply(h.status());
  auto t = bb.type(*h);
  if (!t)
    return reply(t.status());
  auto v = codec::from_json(value, *t, "variable " + name + " (" + type_name(*t) + ")");
  if (!v)
    return bad(v.message());
  return reply(bb.write(*h, *v));
}

std::string str(const json &j, const char *k) {
  auto it = j.find(k);
  return it != j.end() && it->is_string() ? it->get<std::string>() : std::string();
}

double num(const json &j, const char *k, double def) {
  auto it = j.find(k);
  return it != j.end() && it->is_number() ? it->get<double>() : def;
}

Reply run(Blackboard &bb, const std::vector<std::string> &allow, const std::string &bb_name,
          const json &c) {
  if (!c.is_object())
    return bad("a command is a JSON object with a \"verb\"");
  std::string verb = str(c, "verb"), comp = str(c, "component"), name = str(c, "name"),
              dst = str(c, "dst");
  std::string target = steer_target(verb, comp, name, dst);
  if (target.empty())
    return bad("bad command: expected a verb (activate, deactivate, modulate, connect, "
               "disconnect, set) and what it names");
  if (!allowed(allow, target))
    return {false, 3,
            "fb-web on '" + bb_name + "' does not allow '" + target + "' (--allow-write)"};
  if (verb == "activate" || verb == "modulate") {
    Settings s;
    if (Reply r = settings(bb, comp, c.contains("params") ? c["params"] : json(), s); !r.ok)
      return r;
    return reply(verb == "activate" ? activate(bb, comp, kOperator, true, s)
                                    : modulate(bb, comp, s));
  }
  if (verb == "deactivate") {
    if (auto cc = component(bb, comp); !cc)
      return reply(cc.status());
    return reply(deactivate(bb, comp, kOperator, true));
  }
  if (verb == "connect")
    return reply(bb.connect(str(c, "src"), dst, num(c, "gain", 1), num(c, "offset", 0)));
  if (verb == "disconnect")
    return reply(bb.disconnect(dst));
  return set_var(bb, name, c.contains("value") ? c["value"] : json());
}

} // namespace

std::string steer_target(const std::string &verb, const std::string &component,
                         const std::string &name, const std::string &dst) {
  if (verb == "activate" || verb == "deactivate" || verb == "modulate")
    return component.empty() ? "" : verb + ":" + component;
  if (verb == "connect" || verb == "disconnect")
    return dst.empty() ? "" : verb + ":" + dst;
  if (verb == "set")
    return name;
  return "";
}

bool allowed(const std::vector<std::string> &allow, const std::string &target) {
  for (auto &g : allow)
    if (fnmatch(g.c_str(), target.c_str(), 0) == 0)
      return true;
  return false;
}

Reply steer(Blackboard &bb, const std::vector<std::string> &allow, const std::string &bb_name,
            const std::string &command) {
  json c = json::parse(command, nullptr, false);
  if (c.is_discarded())
    return bad("a command must be JSON");
  try { // nothing a client sends may end the process
    return run(bb, allow, bb_name, c);
  } catch (const std::exception &e) {
    return bad(std::string("the command failed: ") + e.what());
  }
}

} // namespace fb::web
