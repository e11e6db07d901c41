// A component's contract: the typed members' declarations added to it, the references checked
// against it, and its JSON (Name/contract, --contract).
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
      if (!p.fields.empty())
        o["fields"] = p.fields;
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

// The member's declaration into the contract: a name declared twice (by two members, or by a
// member and the static list) is an error, and so is one that is bad once expanded.
Status add_declaration(const detail::Binding &b, Contract &k) {
  std::string what = k.name + ": " + kind_name(b.kind()) + " '" + b.declared() + "'";
  const detail::Decl &d = b.decl();
  std::string var = b.kind() == detail::Binding::param ? k.name + "/param/" + b.declared()
                                                       : full(k.name, b.declared());
  if (auto st = validate_name(var); !st)
    return {Errc::invalid_argument, what + ": " + st.message()};
  if (b.kind() == detail::Binding::param) {
    for (auto &p : k.params)
      if (p.name == b.declared())
        return {Errc::invalid_argument, what + " is declared twice"};
    if (!(d.min <= d.def && d.def <= d.max))
      return {Errc::invalid_argument, what + ": default outside its range"};
    k.params.push_back({b.declared(), b.type(), d.def, d.min, d.max, d.doc});
    return {};
  }
  auto &list = b.kind() == detail::Binding::input ? k.inputs : k.outputs;
  for (auto &p : list)
    if (full(k.name, p.name) == var)
      return {Errc::invalid_argument, what + " is declared twice"};
  list.push_back({b.declared(), b.type(), d.doc, d.min, d.max, d.feedback, d.fields});
  return {};
}

// A member that only names its port: the same name (after ./ expansion) in the list of its
// kind, the same type. Before the process attaches: a misspelt member is one line and exit 1.
Status check_reference(const detail::Binding &b, const Contract &k) {
  std::string listed;
  Type declared = Type::none;
  auto consider = [&](const std::string &n, Type t, bool same) {
    listed += (listed.empty() ? "" : ", ") + n;
    if (same)
      declared = t;
  };
  if (b.kind() == detail::Binding::param)
    for (auto &p : k.params)
      consider(p.name, p.type, p.name == b.declared());
  else
    for (auto &p : b.kind() == detail::Binding::input ? k.inputs : k.outputs)
      consider(p.name, p.type, full(k.name, p.name) == full(k.name, b.declared()));
  std::string what = k.name + ": " + kind_name(b.kind()) + " '" + b.declared() + "'";
  if (declared == Type::none)
    return {Errc::invalid_argument, what + " is not in the contract (its " + kind_name(b.kind()) +
                                        "s: " + (listed.empty() ? "none" : listed) + ")"};
  if (declared != b.type())
    return {Errc::type_mismatch, what + " is read as " + type_name(b.type()) +
                                     ", the contract declares " + type_name(declared)};
  return {};
}

} // namespace

Status complete_contract(const std::vector<detail::Binding *> &bs, Contract &k) {
  for (auto *b : bs)
    if (b->decl().declares)
      if (auto st = add_declaration(*b, k); !st)
        return st;
  for (auto *b : bs)
    if (!b->decl().declares)
      if (auto st = check_reference(*b, k); !st)
        return st;
  return {};
}

} // namespace fb
