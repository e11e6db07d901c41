// The page's session: see page.hpp.
#include "page.hpp"

#include <cstdio>
#include <nlohmann/json.hpp>

namespace fb::web {

using json = nlohmann::json;

namespace {
std::string q(const std::string &s) { // a JSON string
  return json(s).dump(-1, ' ', false, json::error_handler_t::replace);
}
std::string num(double d) {
  if (!std::isfinite(d))
    return "null";
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", d);
  return b;
}
std::string precise(double d) {
  char b[40];
  std::snprintf(b, sizeof b, "%.3f", d);
  return b;
}
} // namespace

PageSession::PageSession(Hub &hub, std::vector<std::string> allow, std::string bb_name,
                         double var_hz)
    : hub_(hub), allow_(std::move(allow)), bb_name_(std::move(bb_name)), var_hz_(var_hz) {}

PageSession::~PageSession() {
  frames(false);
}

void PageSession::frames(bool on) {
  if (on != frames_)
    hub_.want_frames += on ? 1 : -1;
  frames_ = on;
}

void PageSession::open(Out &out) {
  out.text(json{{"type", "hello"},
                {"blackboard", bb_name_},
                {"allow", allow_},
                {"var_hz", var_hz_},
                {"t", wall_ms()}}
               .dump(-1, ' ', false, json::error_handler_t::replace));
}

void PageSession::flush(Out &out) {
  auto [comps, cv] = hub_.components();
  if (cv != comps_version_ && !comps.empty()) {
    comps_version_ = cv;
    out.text("{\"type\":\"components\"," + comps.substr(1));
  }
  std::string vars;
  seen_version_ = hub_.changed_since(seen_version_, [&](const Var &v) {
    vars += vars.empty() ? "" : ",";
    vars += "{\"n\":" + q(v.name) + ",\"ty\":\"" + type_name(v.type) + "\"";
    if (v.gone) {
      vars += ",\"gone\":true}";
      return;
    }
    vars += ",\"m\":" + (v.json.empty() ? std::string("null") : v.json);
    if (!v.summary.empty())
      vars += ",\"s\":" + q(v.summary);
    vars += ",\"q\":" + std::to_string(v.seq) + ",\"r\":" + num(v.rate_hz) +
            ",\"w\":" + q(v.writer) + ",\"l\":" + q(v.link_src) +
            ",\"at\":" + precise(v.read_wall_ms) + "}";
  });
  if (!vars.empty())
    out.text("{\"type\":\"vars\",\"t\":" + precise(wall_ms()) + ",\"vars\":[" + vars + "]}");
  std::string lines;
  log_seen_ = hub_.log_since(
      log_seen_, [&](const LogEntry &e) { lines += (lines.empty() ? "" : ",") + e.page; });
  if (!lines.empty())
    out.text("{\"type\":\"log\",\"lines\":[" + lines + "]}");
  if (!frames_)
    return;
  auto f = hub_.frame();
  if (!f || f->version <= frame_version_)
    return;
  frame_version_ = f->version;
  std::string b;
  b.reserve(4 + f->meta.size() + f->jpeg.size());
  auto n = std::uint32_t(f->meta.size());
  for (int i = 0; i < 4; ++i)
    b.push_back(char((n >> (8 * i)) & 0xff));
  b += f->meta;
  b.append(reinterpret_cast<const char *>(f->jpeg.data()), f->jpeg.size());
  out.binary(std::move(b));
}

void PageSession::on_text(std::string_view s, Out &out) {
  json j = json::parse(s, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j["type"].is_string())
    return out.text(reply(0, false, 1, "expected a JSON object with a \"type\""));
  std::string type = j["type"];
  if (type == "frames")
    return frames(j["on"].is_boolean() && j["on"].get<bool>());
  if (type == "history") {
    std::vector<std::string> names;
    if (j["names"].is_array())
      for (auto &n : j["names"])
        if (n.is_string())
          names.push_back(n.get<std::string>());
    return out.text(hub_.history_json(names));
  }
  if (type == "command") {
    std::uint32_t id = j["id"].is_number_unsigned() ? j["id"].get<std::uint32_t>() : 0;
    j.erase("type");
    j.erase("id");
    return out.steer(id, j.dump());
  }
  out.text(reply(0, false, 1, "unknown message type '" + type + "'"));
}

std::string PageSession::reply(std::uint32_t id, bool ok, int code, const std::string &message) {
  return json{{"type", "reply"}, {"id", id}, {"ok", ok}, {"code", code}, {"message", message}}.dump(
      -1, ' ', false, json::error_handler_t::replace);
}

} // namespace fb::web
