// Commands from the network (fbctl --remote, any DDS client): each is answered, with what it
// did or why not. Reading (snapshot) is open, but shows only what this bridge publishes; every
// change must match --allow-write. A retried command (its reply was lost, or the requester sent
// before it matched us) is answered again and not acted on twice.
#include <cmath>
#include <cstdio>

#include "bridge.hpp"
#include "fb/activation.hpp"

namespace fb::bridge {

namespace {
constexpr std::size_t kRecentReplies = 64;     // the retry cache
constexpr std::size_t kMaxSnapshotVars = 1024; // one reply's variables
const char *const kVerbs[kVerbCount] = {"set",     "activate",   "deactivate", "modulate",
                                        "connect", "disconnect", "snapshot"};
} // namespace

void Bridge::inbound(const std::atomic<bool> &stop) {
  while (!stop && !stop_)
    for (auto &c : net_.take_commands(std::chrono::milliseconds(100)))
      command(c);
}

void Bridge::command(const CommandSample &c) {
  if (c.blackboard != cfg_.bb_name)
    return;
  for (auto &r : recent_)
    if (r.first == c.from && r.second.id == c.id) {
      net_.reply(r.second);
      return;
    }
  ReplySample rep;
  rep.from = c.from;
  rep.id = c.id;
  rep.blackboard = cfg_.bb_name;
  Status st;
  try { // nothing from the network may end the process
    st = execute(c, rep.variables);
  } catch (const std::exception &e) {
    st = {Errc::invalid_argument, std::string("the command failed: ") + e.what()};
  }
  // A refused or malformed command is a rejection (one a peer might repeat to probe us); one that
  // names what is not there (a typo) is only answered.
  if (!st && (st.code() == Errc::refused || st.code() == Errc::invalid_argument))
    reject(std::string("command ") +
               (c.verb >= 0 && c.verb < kVerbCount ? kVerbs[c.verb] : std::to_string(c.verb)) +
               " '" + c.name + "' from " + c.from,
           st.message());
  rep.code = exit_status(st.code());
  rep.message = st ? "ok" : st.message();
  net_.reply(rep);
  rep.variables.clear(); // the retry cache keeps the answer, not the snapshot's values
  recent_.emplace_back(c.from, std::move(rep));
  if (recent_.size() > kRecentReplies)
    recent_.pop_front();
}

Status Bridge::execute(const CommandSample &c, std::vector<VariableSample> &vars) {
  if (c.verb < 0 || c.verb >= kVerbCount)
    return {Errc::invalid_argument, "unknown command verb " + std::to_string(c.verb)};
  const Verb verb = Verb(c.verb);
  if (verb == Verb::snapshot)
    return snapshot(c.name, vars);
  // What a command writes: a variable, a link's destination, or a component.
  std::string target = verb == Verb::set ? c.name
                       : (verb == Verb::connect || verb == Verb::disconnect)
                           ? std::string(kVerbs[c.verb]) + ":" + c.name2
                           : std::string(kVerbs[c.verb]) + ":" + c.name;
  if (!allowed(target))
    return {Errc::refused,
            "fb-bridge on '" + cfg_.bb_name + "' does not allow '" + target + "' (--allow-write)"};
  switch (verb) {
  case Verb::set:
    return set(c.name, c.value);
  case Verb::activate:
  case Verb::modulate:
    return settle(c);
  case Verb::deactivate: // the remote operator's own hold; force (gain 1): every hold
    return operator_deactivate(bb_, c.name, "fbctl-remote", c.gain == 1);
  case Verb::connect:
    return bb_.connect(c.name, c.name2, c.gain, c.offset);
  case Verb::disconnect:
    return operator_disconnect(bb_, c.name2, c.gain == 1);
  default:
    return {Errc::invalid_argument, "unknown command"};
  }
}

Status Bridge::set(const std::string &name, const Value &v) {
  if (name.rfind("Bridge/", 0) == 0 || name.rfind("sys/", 0) == 0)
    return {Errc::refused, "'" + name + "' belongs to the blackboard's own bridge or fbd"};
  if (v.index() == 0)
    return {Errc::invalid_argument, "set " + name + ": no value"};
  if (auto h = bb_.find(name)) {
    auto ht = bb_.type(*h);
    Type have = ht ? *ht : Type::none;
    if (have != type_of(v))
      return {Errc::type_mismatch,
              "variable '" + name + "' is " + type_name(have) + ", not " + type_name(type_of(v))};
  }
  return bb_.set(name, v);
}

// activate and modulate: the parameters as the component's contract types them ("freq" is the
// step frequency).
Status Bridge::settle(const CommandSample &c) {
  auto comp = component(bb_, c.name);
  if (!comp)
    return comp.status();
  Settings s;
  for (auto &[k, x] : c.params) {
    if (k == "freq") {
      s.freq_hz = x;
      continue;
    }
    const ParamSpec *spec = nullptr;
    for (auto &p : comp->params)
      if (p.name == k)
        spec = &p;
    if (!spec)
      return {Errc::not_found, "component '" + c.name + "' has no parameter '" + k + "'"};
    if (spec->type == Type::boolean)
      s.params.emplace_back(k, Value{x != 0});
    else if (spec->type == Type::int64)
      s.params.emplace_back(k, Value{std::int64_t(std::llround(x))});
    else
      s.params.emplace_back(k, Value{x});
  }
  if (Verb(c.verb) == Verb::activate)
    return activate(bb_, c.name, "fbctl-remote", true, s);
  return modulate(bb_, c.name, s);
}

// The values of what this bridge publishes, matching glob (images: their header only; fetch the
// pixels from the stream).
Status Bridge::snapshot(const std::string &glob, std::vector<VariableSample> &vars) {
  for (auto &v : bb_.list(glob.empty() ? "*" : glob)) {
    if (!publish_match(v.name) || vars.size() >= kMaxSnapshotVars)
      continue;
    VariableSample s = keyed(v.name);
    s.seq = v.seq;
    s.stamp_ns = v.stamp_ns;
    s.writer = v.writer;
    s.writer_pid = v.writer_pid;
    if (v.type == Type::blob) {
      BlobSample b;
      b.encoding = "none";
      auto bh = bb_.find(v.name);
      if (auto view = bh ? bb_.view(*bh) : Result<BlobView>(Errc::not_found, "")) {
        auto &h = view->header();
        b.width = h.width, b.height = h.height, b.format = std::uint32_t(h.format);
        b.frame = h.frame;
      }
      s.blob = b;
    } else if (v.seq) {
      auto smp = bb_.get(v.name);
      if (!smp)
        continue;
      s.value = std::move(smp->value);
    }
    vars.push_back(std::move(s));
  }
  return {};
}

} // namespace fb::bridge
