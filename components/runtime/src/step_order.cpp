#include "fb/step_order.hpp"

#include <algorithm>
#include <nlohmann/json.hpp>
#include <set>

#include "runtime.hpp"

namespace fb {

namespace {

// The full names in a contract's array of ports, but its feedback inputs (they order nothing).
std::optional<std::vector<std::string>> names_in(const nlohmann::json &ports, bool inputs) {
  if (!ports.is_array())
    return std::nullopt;
  std::vector<std::string> out;
  for (auto &p : ports) {
    if (!p.is_object() || !p.contains("name") || !p["name"].is_string())
      return std::nullopt;
    if (!(inputs && p.value("feedback", false) == true))
      out.push_back(p["name"].get<std::string>());
  }
  return out;
}

} // namespace

Dataflow dataflow_of(const Contract &c) {
  Dataflow d{c.name, c.order, {}, {}};
  for (auto &p : c.inputs)
    if (!p.feedback)
      d.reads.push_back(full(c.name, p.name));
  for (auto &p : c.outputs)
    d.writes.push_back(full(c.name, p.name));
  return d;
}

std::optional<Dataflow> parse_dataflow(std::string_view js) {
  auto j = nlohmann::json::parse(js, nullptr, false);
  if (!j.is_object() || !j.contains("name") || !j["name"].is_string() || !j.contains("order") ||
      !j["order"].is_number_integer() || !j.contains("inputs") || !j.contains("outputs"))
    return std::nullopt;
  auto in = names_in(j["inputs"], true), out = names_in(j["outputs"], false);
  if (!in || !out)
    return std::nullopt;
  // contract_json writes full names
  return Dataflow{j["name"].get<std::string>(), j["order"].get<int>(), std::move(*in),
                  std::move(*out)};
}

StepOrders step_orders(const std::vector<Dataflow> &cs, const std::vector<Link> &links) {
  StepOrders r;
  const std::size_t n = cs.size();
  // What each reads, links followed: a reader of a link's dst reads its src too.
  std::vector<std::set<std::string>> reads(n);
  for (std::size_t b = 0; b < n; ++b)
    for (auto &v : cs[b].reads) {
      reads[b].insert(v);
      for (auto &l : links)
        if (l.dst == v)
          reads[b].insert(l.src);
    }
  // before[b]: the components that write something b reads.
  std::vector<std::vector<std::size_t>> before(n);
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = 0; b < n; ++b) {
      if (a == b)
        continue;
      bool feeds = false;
      for (auto &w : cs[a].writes)
        feeds |= reads[b].count(w) > 0;
      if (feeds) {
        before[b].push_back(a);
        r.after[cs[b].name].push_back(cs[a].name);
      }
    }
  std::vector<int> ord(n);
  for (std::size_t i = 0; i < n; ++i)
    ord[i] = cs[i].floor;
  // Longest path by relaxation: n rounds settle any acyclic graph; a change after them is a
  // cycle, whose members are found as those still changing.
  std::set<std::size_t> moving;
  for (std::size_t round = 0; round <= n; ++round) {
    moving.clear();
    for (std::size_t b = 0; b < n; ++b)
      for (std::size_t a : before[b])
        if (ord[a] + 1 > ord[b]) {
          ord[b] = ord[a] + 1;
          moving.insert(b);
        }
    if (moving.empty())
      break;
  }
  if (!moving.empty()) {
    for (std::size_t i = 0; i < n; ++i)
      ord[i] = cs[i].floor;
    for (std::size_t i : moving)
      r.cycle.push_back(cs[i].name);
  }
  for (std::size_t i = 0; i < n; ++i)
    r.order[cs[i].name] = ord[i];
  return r;
}

StepTable step_table(const Blackboard &bb, const Contract *self) {
  StepTable t;
  if (self)
    t.components.push_back(dataflow_of(*self));
  for (auto &c : components(bb)) {
    if ((self && c.name == self->name) || c.state == ComponentState::not_running ||
        c.state == ComponentState::crashed)
      continue;
    auto h = bb.find(c.name + "/contract");
    auto v = h ? bb.view(*h) : Result<BlobView>(h.error());
    if (!v)
      continue;
    auto bytes = v->data();
    if (auto d = parse_dataflow({reinterpret_cast<const char *>(bytes.data()), bytes.size()}))
      t.components.push_back(std::move(*d));
  }
  for (auto &l : bb.links())
    t.links.push_back({l.dst, l.src});
  t.orders = step_orders(t.components, t.links);
  return t;
}

} // namespace fb
