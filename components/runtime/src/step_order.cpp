#include "fb/step_order.hpp"

#include <algorithm>
#include <set>

#include "fb/component.hpp"

namespace fb {

namespace {

// "./x" names a variable under the component's own name.
std::string full_name(const std::string &comp, const std::string &var) {
  return var.rfind("./", 0) == 0 ? comp + "/" + var.substr(2) : var;
}

// The value of the JSON string starting at s[i] == '"'; i ends past its closing quote.
std::optional<std::string> json_string(std::string_view s, std::size_t &i) {
  if (i >= s.size() || s[i] != '"')
    return std::nullopt;
  std::string o;
  for (++i; i < s.size(); ++i) {
    char c = s[i];
    if (c == '"') {
      ++i;
      return o;
    }
    if (c == '\\') {
      if (++i >= s.size())
        return std::nullopt;
      c = s[i] == 'n' ? '\n' : s[i];
    }
    o += c;
  }
  return std::nullopt;
}

// The "name"s of the objects in the array under key (contract_json writes "name" first).
std::optional<std::vector<std::string>> names_in(std::string_view js, std::string_view key) {
  std::string pat = "\"" + std::string(key) + "\":[";
  std::size_t i = js.find(pat);
  if (i == std::string_view::npos)
    return std::nullopt;
  std::vector<std::string> out;
  for (i += pat.size(); i < js.size();) {
    if (js[i] == ']')
      return out;
    if (js.compare(i, 9, "{\"name\":\"") != 0)
      return std::nullopt;
    i += 8;
    auto n = json_string(js, i);
    if (!n)
      return std::nullopt;
    std::size_t start = i;
    // Skip the rest of the object: strings may hold braces, so step over them whole.
    while (i < js.size() && js[i] != '}') {
      if (js[i] == '"') {
        if (!json_string(js, i))
          return std::nullopt;
      } else {
        ++i;
      }
    }
    // A feedback input (contract_json writes the flag last) orders nothing.
    static constexpr std::string_view kFeedback = ",\"feedback\":true";
    if (i < kFeedback.size() || js.substr(i - kFeedback.size(), kFeedback.size()) != kFeedback ||
        i - kFeedback.size() < start)
      out.push_back(*n);
    if (++i < js.size() && js[i] == ',')
      ++i;
  }
  return std::nullopt;
}

} // namespace

Dataflow dataflow_of(const Contract &c) {
  Dataflow d{c.name, c.order, {}, {}};
  for (auto &p : c.inputs)
    if (!p.feedback)
      d.reads.push_back(full_name(c.name, p.name));
  for (auto &p : c.outputs)
    d.writes.push_back(full_name(c.name, p.name));
  return d;
}

std::optional<Dataflow> parse_dataflow(std::string_view js) {
  Dataflow d;
  std::size_t i = js.find("{\"name\":\"");
  if (i != 0)
    return std::nullopt;
  i = 8;
  auto n = json_string(js, i);
  std::size_t o = js.find(",\"order\":");
  auto in = names_in(js, "inputs"), out = names_in(js, "outputs");
  if (!n || o == std::string_view::npos || !in || !out)
    return std::nullopt;
  d.name = *n;
  d.floor = std::atoi(std::string(js.substr(o + 9, 12)).c_str());
  d.reads = std::move(*in); // contract_json writes full names
  d.writes = std::move(*out);
  return d;
}

StepOrders step_orders(const std::vector<Dataflow> &cs) {
  StepOrders r;
  const std::size_t n = cs.size();
  // before[b]: the components that write something b reads.
  std::vector<std::vector<std::size_t>> before(n);
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = 0; b < n; ++b) {
      if (a == b)
        continue;
      bool feeds = false;
      for (auto &w : cs[a].writes)
        feeds |= std::find(cs[b].reads.begin(), cs[b].reads.end(), w) != cs[b].reads.end();
      if (feeds)
        before[b].push_back(a);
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

} // namespace fb
