// fb-record info: what a recording holds, read from its whole data section (like `mcap info`,
// but also for a file whose recorder was killed: it says where the readable part ends).
#include <cstdio>
#include <ctime>
#include <nlohmann/json.hpp>

#include "fb/record.hpp"
#include "fb/record/messages.hpp"
#include "fb/types.hpp"

namespace fb::record {

namespace {

std::string human_bytes(std::uint64_t b) {
  char s[32];
  if (b >= 10u << 20)
    std::snprintf(s, sizeof s, "%.1f MiB", double(b) / (1 << 20));
  else if (b >= 10u << 10)
    std::snprintf(s, sizeof s, "%.1f KiB", double(b) / (1 << 10));
  else
    std::snprintf(s, sizeof s, "%llu B", (unsigned long long)b);
  return s;
}

std::vector<std::string> components_of(const std::string &registry_json) {
  std::vector<std::string> out;
  auto j = nlohmann::json::parse(registry_json, nullptr, false);
  if (j.is_discarded() || !j.contains("components") || !j["components"].is_array())
    return out;
  try { // a field of another type (a hand-made file): the components read so far
    for (auto &c : j["components"])
      if (c.is_object() && c.value("name", nlohmann::json()).is_string())
        out.push_back(c["name"].get<std::string>() + " (" + c.value("state", std::string("?")) +
                      ")");
  } catch (const nlohmann::json::exception &) {
  }
  return out;
}

} // namespace

Result<Info> info(const std::string &path) {
  Info i;
  std::map<std::uint16_t, std::string> schema_names;
  std::map<std::uint16_t, ChannelInfo> chans;
  std::string last_registry;
  mcap::Visitor v;
  v.header = [&](const std::string &profile, const std::string &lib) {
    i.profile = profile, i.library = lib;
  };
  v.schema = [&](const mcap::Schema &s) { schema_names[s.id] = s.name; };
  v.channel = [&](const mcap::Channel &c) {
    ChannelInfo &ci = chans[c.id];
    ci.id = c.id, ci.topic = c.topic, ci.encoding = c.message_encoding;
    ci.schema = schema_names.count(c.schema_id) ? schema_names[c.schema_id] : "";
    i.clock_offset_ns = msg::clock_offset(c.metadata);
  };
  v.message = [&](const mcap::Message &m) {
    auto it = chans.find(m.channel_id);
    if (it == chans.end())
      return;
    ++it->second.messages;
    it->second.bytes += m.data.size();
    i.start_ns = i.messages ? std::min(i.start_ns, m.log_time) : m.log_time;
    i.end_ns = i.messages ? std::max(i.end_ns, m.log_time) : m.log_time;
    ++i.messages;
    if (it->second.topic == "fb/registry")
      last_registry = std::string(m.data);
  };
  v.metadata = [&](const std::string &name, const mcap::StringMap &kv) {
    if (name == "fb-record")
      i.metadata = kv;
  };
  v.chunk = [&](const std::string &comp, std::uint64_t packed, std::uint64_t raw) {
    ++i.chunks;
    i.compressed += packed, i.uncompressed += raw;
    std::string c = comp.empty() ? "none" : comp;
    if (std::find(i.compressions.begin(), i.compressions.end(), c) == i.compressions.end())
      i.compressions.push_back(c);
  };
  auto end = mcap::scan(path, v);
  if (!end)
    return end.error();
  i.complete = end->complete;
  i.stopped = end->stopped;
  i.damaged = end->damaged;
  i.file_bytes = end->size;
  for (auto &[id, c] : chans) {
    auto d = i.metadata.find("dropped/" + c.topic);
    if (d != i.metadata.end())
      c.dropped = std::strtoull(d->second.c_str(), nullptr, 10);
    i.channels.push_back(c);
  }
  i.components = components_of(last_registry);
  return i;
}

std::string format_info(const std::string &path, const Info &i) {
  std::string s;
  char line[512];
  auto add = [&](const char *fmt, auto... a) {
    std::snprintf(line, sizeof line, fmt, a...);
    s += line;
  };
  double dur = double(i.end_ns - i.start_ns) / 1e9;
  add("file:        %s (%s)\n", printable(path).c_str(), human_bytes(i.file_bytes).c_str());
  add("library:     %s\n", printable(i.library).c_str());
  std::string state = !i.complete         ? "not finished: " + i.stopped
                      : i.damaged.empty() ? "complete"
                                          : "damaged: " + std::to_string(i.damaged.size()) +
                                                " record(s) unreadable, the rest intact";
  if (!i.complete || !i.damaged.empty())
    state += "; fb-record recover FILE writes every intact chunk to FILE.recovered.mcap";
  add("state:       %s\n", state.c_str());
  for (auto &d : i.damaged)
    add("             %s\n", printable(d).c_str());
  char when[64] = "";
  if (i.clock_offset_ns && i.messages) {
    std::time_t secs = std::time_t(i.start_ns / 1'000'000'000u);
    std::tm utc{};
    gmtime_r(&secs, &utc);
    std::strftime(when, sizeof when, "%Y-%m-%d %H:%M:%S UTC, ", &utc);
  }
  add("duration:    %.3f s (%sfrom %.3f s to %.3f s on the blackboard clock)\n", dur, when,
      double(i.start_ns - i.clock_offset_ns) / 1e9, double(i.end_ns - i.clock_offset_ns) / 1e9);
  std::string comps;
  for (auto &c : i.compressions)
    comps += (comps.empty() ? "" : ", ") + c;
  add("chunks:      %llu (%s; %s -> %s)\n", (unsigned long long)i.chunks,
      comps.empty() ? "none" : comps.c_str(), human_bytes(i.uncompressed).c_str(),
      human_bytes(i.compressed).c_str());
  add("messages:    %llu\n", (unsigned long long)i.messages);
  if (i.metadata.count("blackboard"))
    add("recorded:    blackboard '%s', %s clock, ended: %s, dropped %s\n",
        printable(i.metadata.at("blackboard")).c_str(),
        i.metadata.count("clock") ? printable(i.metadata.at("clock")).c_str() : "?",
        i.metadata.count("ended") ? i.metadata.at("ended").c_str() : "?",
        i.metadata.count("dropped") ? i.metadata.at("dropped").c_str() : "?");
  add("channels:    %zu\n", i.channels.size());
  for (auto &c : i.channels)
    add("  %-36s %8llu msgs %10s  %-26s dropped %llu\n", printable(c.topic).c_str(),
        (unsigned long long)c.messages, human_bytes(c.bytes).c_str(), printable(c.schema).c_str(),
        (unsigned long long)c.dropped);
  std::string cs;
  for (auto &c : i.components)
    cs += (cs.empty() ? "" : ", ") + c;
  add("components:  %s\n", cs.empty() ? "(none recorded)" : printable(cs).c_str());
  return s;
}

} // namespace fb::record
