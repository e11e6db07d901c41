#include "snapshot.hpp"

#include <cmath>
#include <cstdlib>
#include <map>
#include <optional>
#include <set>

#include "fb/activation.hpp"
#include "fb/codec/json.hpp"

namespace fb::cli {

using json = nlohmann::json;

namespace {

constexpr int kMaxChain = 16; // the blackboard's link depth limit (connect() enforces it too)
constexpr std::size_t kMaxString = 255, kMaxVector = 64;

Error err(Errc c, std::string m) {
  return Error{c, std::move(m)};
}

bool numeric(Type t) {
  return t == Type::boolean || t == Type::int64 || t == Type::float64;
}

// Component parameters and frequencies get the range modulate enforces, before anything is written.
Status check_range(const std::map<std::string, ComponentInfo> &comps, const std::string &name,
                   const Value &v, const std::string &file) {
  auto slash = name.find('/');
  if (slash == std::string::npos)
    return {};
  auto it = comps.find(name.substr(0, slash));
  if (it == comps.end())
    return {};
  std::string rest = name.substr(slash + 1);
  double x = std::holds_alternative<double>(v)         ? std::get<double>(v)
             : std::holds_alternative<std::int64_t>(v) ? double(std::get<std::int64_t>(v))
             : std::holds_alternative<bool>(v)         ? double(std::get<bool>(v))
                                                       : NAN;
  if (rest == "freq") {
    if (!(x > 0 && x <= 1000))
      return {Errc::invalid_argument,
              "'" + file + "': '" + name + "' = " + to_string(v) + " is out of range (0, 1000] Hz"};
    return {};
  }
  if (rest.rfind("param/", 0) != 0)
    return {};
  std::string p = rest.substr(6);
  for (auto &spec : it->second.params)
    if (spec.name == p) {
      if ((spec.min != 0 || spec.max != 0) && !(x >= spec.min && x <= spec.max))
        return {Errc::invalid_argument, "'" + file + "': '" + name + "' = " + to_string(v) +
                                            " is out of range [" + to_string(Value{spec.min}) +
                                            ", " + to_string(Value{spec.max}) + "]"};
      return {};
    }
  return {Errc::not_found,
          "'" + file + "': component '" + it->first + "' has no parameter '" + p + "'"};
}

Result<std::vector<LinkInfo>> plan_links(const Blackboard &bb, const json &j,
                                         const std::string &file,
                                         const std::map<std::string, Type> &types) {
  std::vector<LinkInfo> out;
  if (!j.contains("links"))
    return out;
  if (!j["links"].is_array())
    return err(Errc::invalid_argument, "'" + file + "': \"links\" must be an array");
  std::map<std::string, std::string> up; // dst -> src, as it will be after the load
  for (auto &l : bb.links())
    up[l.dst] = l.src;
  for (auto &l : j["links"]) {
    if (!l.is_object() || !l.contains("src") || !l.contains("dst") || !l["src"].is_string() ||
        !l["dst"].is_string())
      return err(Errc::invalid_argument, "'" + file +
                                             "': a link needs \"src\" and \"dst\" strings, got " +
                                             l.dump().substr(0, 60));
    LinkInfo li{l["src"].get<std::string>(), l["dst"].get<std::string>(), 1, 0};
    for (const char *k : {"gain", "offset"})
      if (l.contains(k)) {
        if (!l[k].is_number() || !std::isfinite(l[k].get<double>()))
          return err(Errc::invalid_argument, "'" + file + "': link " + li.src + " -> " + li.dst +
                                                 ": \"" + k + "\" must be a finite number");
        (std::string(k) == "gain" ? li.gain : li.offset) = l[k].get<double>();
      }
    for (auto *n : {&li.src, &li.dst}) {
      if (auto st = validate_name(*n); !st)
        return st.error();
      if (!types.count(*n))
        return err(Errc::not_found, "'" + file + "': link " + li.src + " -> " + li.dst +
                                        ": no variable '" + *n + "'");
    }
    Type st = types.at(li.src), dt = types.at(li.dst);
    if (!numeric(st) || !(dt == Type::int64 || dt == Type::float64))
      return err(Errc::type_mismatch, "'" + file + "': link " + li.src + " -> " + li.dst +
                                          ": links carry numbers into an int or double variable");
    up[li.dst] = li.src;
    out.push_back(li);
  }
  for (auto &[dst, src] : up) { // acyclic, and no chain deeper than the limit
    std::string cur = dst;
    int depth = 0;
    while (up.count(cur)) {
      cur = up[cur];
      if (cur == dst)
        return err(Errc::cycle,
                   "'" + file + "': the links would form a cycle through '" + dst + "'");
      if (++depth > kMaxChain)
        return err(Errc::invalid_argument, "'" + file + "': the chain of links into '" + dst +
                                               "' would be deeper than " +
                                               std::to_string(kMaxChain));
    }
  }
  return out;
}

} // namespace

Result<LoadPlan> plan_load(const Blackboard &bb, const json &j, const std::string &file) {
  if (!j.is_object())
    return err(Errc::invalid_argument,
               "'" + file + "' is not a JSON object (expected fbctl dump output)");
  LoadPlan plan;
  std::map<std::string, ComponentInfo> comps;
  for (auto &c : components(bb))
    comps[c.name] = c;
  std::map<std::string, Type> types; // every variable a link may name: the blackboard's, the file's
  for (auto &v : bb.list("*"))
    types[v.name] = v.type;
  std::set<std::string> seen;
  for (const char *sec : {"params", "variables"}) {
    if (!j.contains(sec))
      continue;
    if (!j[sec].is_object())
      return err(Errc::invalid_argument,
                 "'" + file + "': \"" + std::string(sec) + "\" must be an object");
    for (auto &[name, e] : j[sec].items()) {
      if (auto st = validate_name(name); !st)
        return st.error();
      if (!seen.insert(name).second)
        return err(Errc::invalid_argument, "'" + file + "': '" + name + "' is given twice");
      if (!e.is_object() || !e.contains("type") || !e.contains("value") || !e["type"].is_string())
        return err(Errc::invalid_argument,
                   "'" + file + "': entry '" + name + "' needs \"type\" (a string) and \"value\"");
      auto t = parse_type(e["type"].get<std::string>());
      if (!t)
        return t.error();
      auto v = codec::from_json(e["value"], *t, "'" + name + "' in " + file);
      if (!v)
        return v.error();
      auto have = types.find(name);
      if (have != types.end() && have->second != *t)
        return err(Errc::type_mismatch, "'" + file + "': '" + name + "' is " +
                                            type_name(have->second) + " here, " + type_name(*t) +
                                            " in the file");
      if (auto st = check_range(comps, name, *v, file); !st)
        return st.error();
      if (have != types.end())
        if (auto h = bb.find(name))
          if (auto st = bb.check_write(*h, *v); !st)
            return err(st.code(), "'" + file + "': " + st.message());
      if (have == types.end()) {
        plan.declare.push_back(name);
        plan.declare_types.push_back(*t);
        types[name] = *t;
      }
      plan.values.emplace_back(name, *v);
    }
  }
  auto d = bb.daemon_info();
  std::size_t room = d.capacity > d.used ? d.capacity - d.used : 0;
  if (plan.declare.size() > room)
    return err(Errc::full, "'" + file + "' needs " + std::to_string(plan.declare.size()) +
                               " new variables, blackboard '" + d.name + "' has room for " +
                               std::to_string(room));
  auto links = plan_links(bb, j, file, types);
  if (!links)
    return links.error();
  plan.links = std::move(*links);
  return plan;
}

Status apply_load(Blackboard &bb, const LoadPlan &plan) {
  std::vector<std::string> made;
  std::vector<std::pair<LinkInfo, std::optional<LinkInfo>>> linked; // new, and what it replaced
  auto undo = [&](Status why) {
    for (auto it = linked.rbegin(); it != linked.rend(); ++it) {
      if (it->second)
        // Best effort.
        (void)bb.connect(it->second->src, it->second->dst, it->second->gain, it->second->offset);
      else
        (void)bb.disconnect(it->first.dst); // the undo of a failed load: best effort, said by why
    }
    for (auto &n : made)
      (void)bb.remove(n); // the undo of a failed load: best effort, said by why
    return why;
  };
  for (std::size_t i = 0; i < plan.declare.size(); ++i) {
    auto h = bb.declare(plan.declare[i], plan.declare_types[i]);
    if (!h)
      return undo(h.status());
    made.push_back(plan.declare[i]);
  }
  std::map<std::string, LinkInfo> before;
  for (auto &l : bb.links())
    before[l.dst] = l;
  for (auto &l : plan.links) {
    std::optional<LinkInfo> old;
    if (auto it = before.find(l.dst); it != before.end())
      old = it->second;
    if (auto st = bb.connect(l.src, l.dst, l.gain, l.offset); !st)
      return undo(st);
    linked.emplace_back(l, old);
    before[l.dst] = l;
  }
  for (auto &[n, v] : plan.values)
    if (auto st = bb.set(n, v); !st)
      return undo(st);
  return {};
}

} // namespace fb::cli
