// A component's contract: its JSON (Name/contract, --contract) and the typed members' check
// against it.
#include <nlohmann/json.hpp>

#include "fb/codec/json.hpp"
#include "runtime.hpp"

namespace fb {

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

namespace {

const char *kind_name(detail::Binding::Kind k) {
  return k == detail::Binding::input    ? "input"
         : k == detail::Binding::output ? "output"
                                        : "parameter";
}

// Every typed member against the contract: the same name (after ./ expansion) in the list of its
// kind, the same type. Before the process attaches: a misspelt member is one line and exit 1.
} // namespace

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

} // namespace fb
