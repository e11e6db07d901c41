// The components' view for the page: the registry with each one's contract (Name/contract, the
// JSON its runtime published), parameter values and statistics (Name/stats/*).
#include "components.hpp"

#include <nlohmann/json.hpp>

#include "fb/activation.hpp"
#include "fb/codec/json.hpp"

namespace fb::web {

using json = nlohmann::json;

namespace {

json contract_of(const Blackboard &bb, const std::string &name) {
  auto h = bb.find(name + "/contract");
  if (!h)
    return nullptr;
  auto v = bb.view(*h);
  if (!v)
    return nullptr;
  std::string js(reinterpret_cast<const char *>(v->data().data()), v->data().size());
  json c = json::parse(js, nullptr, false);
  return c.is_discarded() ? json(nullptr) : c;
}

json component_json(const Blackboard &bb, const ComponentInfo &c) {
  json j = codec::to_json(c);
  // Only a component that is stepping has figures: a hung, inactive or crashed one shows none
  // instead of the last it published (as fbctl ps).
  bool stepping = c.state == ComponentState::active && c.alive && !c.hung;
  json stats = json::object();
  for (const char *k : {"rate_hz", "jitter_us_p99", "step_us_mean", "cpu_pct", "overruns", "steps",
                        "write_errors"}) {
    auto s = bb.get(c.name + "/stats/" + k);
    stats[k] = stepping && s && s->seq ? codec::to_json(s->value) : json(nullptr);
  }
  json contract = contract_of(bb, c.name);
  for (auto &p : j["params"]) {
    auto cur = bb.get(c.name + "/param/" + p["name"].get<std::string>());
    if (p["doc"] == "" && contract.is_object() && contract["params"].is_array())
      for (auto &cp : contract["params"])
        if (cp.is_object() && cp.contains("name") && cp["name"] == p["name"] &&
            cp.contains("doc") && cp["doc"].is_string())
          p["doc"] = cp["doc"];
    p["value"] = cur && cur->seq ? codec::to_json(cur->value) : json(nullptr);
  }
  j["stats"] = stats;
  j["contract"] = contract;
  return j;
}

} // namespace

std::string components_json(const Blackboard &bb) {
  json cs = json::array(), links = json::array();
  for (auto &c : components(bb))
    cs.push_back(component_json(bb, c));
  for (auto &l : bb.links())
    links.push_back({{"src", l.src}, {"dst", l.dst}, {"gain", l.gain}, {"offset", l.offset}});
  return codec::dump(json{{"clock", bb.clock_mode() == ClockMode::wall ? "wall" : "external"},
                          {"now_ns", bb.now_ns()},
                          {"components", cs},
                          {"links", links}});
}

} // namespace fb::web
