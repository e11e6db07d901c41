// One Foxglove WebSocket connection: see foxglove.hpp. Binary frames are little-endian as the
// protocol's spec has them; everything a client sends is checked before it is used.
#include "foxglove.hpp"

#include <unistd.h>

#include <cstring>
#include <nlohmann/json.hpp>

#include "components.hpp"
#include "fb/record/messages.hpp"

namespace fb::web::fox {

using json = nlohmann::json;
namespace msg = fb::record::msg;

namespace {

void put32(std::string &b, std::uint32_t v) {
  for (int i = 0; i < 4; ++i)
    b.push_back(char((v >> (8 * i)) & 0xff));
}
void put64(std::string &b, std::uint64_t v) {
  for (int i = 0; i < 8; ++i)
    b.push_back(char((v >> (8 * i)) & 0xff));
}
bool get32(std::string_view &b, std::uint32_t &v) {
  if (b.size() < 4)
    return false;
  v = 0;
  for (int i = 0; i < 4; ++i)
    v |= std::uint32_t(static_cast<unsigned char>(b[std::size_t(i)])) << (8 * i);
  b.remove_prefix(4);
  return true;
}

// A member of a client's JSON object, null when it is none or has none (a const json's
// operator[] on a missing key is undefined behaviour).
const json &field(const json &j, const char *k) {
  static const json null;
  if (!j.is_object())
    return null;
  auto it = j.find(k);
  return it == j.end() ? null : *it;
}

const mcap::Schema *schema(std::uint16_t id) {
  static const std::vector<mcap::Schema> all = msg::schemas();
  for (auto &s : all)
    if (s.id == id)
      return &s;
  return nullptr;
}

std::uint16_t schema_of(const Var &v, const std::string &camera) {
  if (v.type == Type::blob)
    return v.name == camera ? msg::kCompressedImage : !v.blob_json.empty() ? msg::kBlob : 0;
  return msg::schema_for(v.type, false, false);
}

std::string message_data(std::uint32_t sub, std::uint64_t t_ns, const std::string &payload) {
  std::string b;
  b.reserve(13 + payload.size());
  b.push_back(char(1));
  put32(b, sub);
  put64(b, t_ns);
  b += payload;
  return b;
}

json channel_json(std::uint32_t id, const std::string &topic, std::uint16_t schema_id) {
  const mcap::Schema *s = schema(schema_id);
  return {{"id", id},           {"topic", topic},
          {"encoding", "json"}, {"schemaName", s->name},
          {"schema", s->data},  {"schemaEncoding", "jsonschema"}};
}

bool has_pose(const Var &v) {
  return v.type == Type::vector && (v.name == "sim/robot" || v.name == "sim/ball");
}

const char *kSteerRequestSchema =
    R"({"type":"object","title":"fb.SteerRequest","properties":{"verb":{"type":"string"},)"
    R"("component":{"type":"string"},"params":{"type":"object"},"src":{"type":"string"},)"
    R"("dst":{"type":"string"},"gain":{"type":"number"},"offset":{"type":"number"},)"
    R"("name":{"type":"string"},"value":{}}})";
const char *kSteerResponseSchema =
    R"({"type":"object","title":"fb.SteerResponse","properties":{"ok":{"type":"boolean"},)"
    R"("code":{"type":"integer"},"message":{"type":"string"}}})";

} // namespace

std::string status(int level, const std::string &message) {
  return json{{"op", "status"}, {"level", level}, {"message", message}}.dump(
      -1, ' ', false, json::error_handler_t::replace);
}

std::uint32_t Channels::id_of(const Var &v, const std::string &camera) {
  if (!schema_of(v, camera))
    return 0;
  auto [it, added] = ids_.try_emplace(v.name, next_);
  if (added)
    topics_[next_++] = v.name;
  return it->second;
}

std::uint32_t Channels::fixed(const std::string &topic) {
  auto [it, added] = ids_.try_emplace(topic, next_);
  if (added)
    topics_[next_++] = topic;
  return it->second;
}

const std::string *Channels::topic_of(std::uint32_t id) const {
  auto it = topics_.find(id);
  return it == topics_.end() ? nullptr : &it->second;
}

Session::Session(Hub &hub, Channels &ch, std::vector<std::string> allow, std::string bb_name,
                 std::string camera)
    : hub_(hub), ch_(ch), allow_(std::move(allow)), bb_name_(std::move(bb_name)),
      camera_(std::move(camera)) {}

Session::~Session() {
  if (counted_)
    --hub_.want_foxglove_frames;
}

void Session::open(Out &out) {
  json caps = json::array();
  if (!allow_.empty())
    caps = {"clientPublish", "services"};
  out.text(json{{"op", "serverInfo"},
                {"name", "fb-web " + bb_name_},
                {"capabilities", caps},
                {"supportedEncodings", {"json"}},
                {"metadata", {{"blackboard", bb_name_}}},
                {"sessionId", std::to_string(getpid()) + "-" + std::to_string(mono_ns())}}
               .dump(-1, ' ', false, json::error_handler_t::replace));
  // The channels that are no variable, as a recording has them: the log and the registry.
  log_channel_ = ch_.fixed(msg::kLogTopic);
  registry_channel_ = ch_.fixed(msg::kRegistryTopic);
  scene_channel_ = ch_.fixed(msg::kSceneTopic);
  tf_channel_ = ch_.fixed(msg::kTransformTopic);
  advertised_[log_channel_] = msg::kLog;
  advertised_[registry_channel_] = msg::kRegistry;
  out.text(json{{"op", "advertise"},
                {"channels",
                 {channel_json(log_channel_, msg::kLogTopic, msg::kLog),
                  channel_json(registry_channel_, msg::kRegistryTopic, msg::kRegistry)}}}
               .dump());
  if (allow_.empty())
    return;
  json def_req = {{"encoding", "json"},
                  {"schemaName", "fb.SteerRequest"},
                  {"schemaEncoding", "jsonschema"},
                  {"schema", kSteerRequestSchema}};
  json def_rep = {{"encoding", "json"},
                  {"schemaName", "fb.SteerResponse"},
                  {"schemaEncoding", "jsonschema"},
                  {"schema", kSteerResponseSchema}};
  out.text(json{{"op", "advertiseServices"},
                {"services",
                 {{{"id", kSteerService},
                   {"name", "fb/steer"},
                   {"type", "fb.Steer"},
                   {"request", def_req},
                   {"response", def_rep},
                   {"requestSchema", kSteerRequestSchema},
                   {"responseSchema", kSteerResponseSchema}}}}}
               .dump());
}

void Session::flush(Out &out) {
  json fresh = json::array(), removed = json::array();
  std::vector<std::string> msgs;
  std::map<std::uint32_t, std::vector<std::uint32_t>> subs_of; // channel -> subscriptions
  std::uint64_t moved = 0; // sim/robot or sim/ball written: the 3D scene's new stamp
  bool robot_moved = false;
  for (auto &[sub, chan] : subs_)
    subs_of[chan].push_back(sub);
  seen_version_ = hub_.changed_since(seen_version_, [&](const Var &v) {
    std::uint32_t id = ch_.id_of(v, camera_);
    if (!id)
      return;
    std::uint32_t pose_id = has_pose(v) ? ch_.fixed(v.name + "/pose") : 0;
    if (pose_id && !v.gone && !v.pose.empty()) {
      moved = std::max(moved, v.stamp_ns + hub_.epoch_offset_ns());
      robot_moved |= v.name == "sim/robot";
    }
    if (v.gone) {
      for (std::uint32_t c : {id, pose_id})
        if (c && advertised_.erase(c))
          removed.push_back(c);
      return;
    }
    if (!advertised_.count(id)) {
      advertised_[id] = schema_of(v, camera_);
      fresh.push_back(channel_json(id, v.name, advertised_[id]));
    }
    if (pose_id && !advertised_.count(pose_id)) {
      advertised_[pose_id] = msg::kPoseInFrame;
      fresh.push_back(channel_json(pose_id, v.name + "/pose", msg::kPoseInFrame));
    }
    if (pose_id && !advertised_.count(scene_channel_)) { // with the first of the two, as recorded
      advertised_[scene_channel_] = msg::kSceneUpdate;
      advertised_[tf_channel_] = msg::kFrameTransform;
      fresh.push_back(channel_json(scene_channel_, msg::kSceneTopic, msg::kSceneUpdate));
      fresh.push_back(channel_json(tf_channel_, msg::kTransformTopic, msg::kFrameTransform));
    }
    const std::string &value = v.type == Type::blob ? v.blob_json : v.json; // camera: frames
    const std::uint64_t t = v.stamp_ns + hub_.epoch_offset_ns();
    for (auto [c, data] : {std::pair{id, &value}, std::pair{pose_id, &v.pose}})
      if (auto it = subs_of.find(c); c && !data->empty() && it != subs_of.end())
        for (std::uint32_t sub : it->second)
          msgs.push_back(message_data(sub, t, *data));
  });
  if (!removed.empty())
    out.text(json{{"op", "unadvertise"}, {"channelIds", removed}}.dump());
  if (!fresh.empty())
    out.text(json{{"op", "advertise"}, {"channels", fresh}}.dump(-1, ' ', false,
                                                                 json::error_handler_t::replace));
  for (auto &m : msgs)
    out.binary(std::move(m));
  send_log(out, subs_of);
  send_registry(out, subs_of, false);
  if (moved)
    send_scene(out, subs_of, moved, robot_moved);
  send_frame(out);
}

// The 3D scene from the latest sim/robot and sim/ball, and the robot's frame when it moved.
void Session::send_scene(Out &out,
                         const std::map<std::uint32_t, std::vector<std::uint32_t>> &subs_of,
                         std::uint64_t t, bool robot_moved) {
  std::vector<double> robot, ball;
  hub_.with_var("sim/robot", [&](const Var &v) { robot = v.where; });
  hub_.with_var("sim/ball", [&](const Var &v) { ball = v.where; });
  std::string scene =
      msg::scene_json(robot.empty() ? nullptr : &robot, ball.empty() ? nullptr : &ball, t);
  std::string tf = robot_moved ? msg::transform_json(robot, t) : std::string();
  for (auto [c, data] : {std::pair{scene_channel_, &scene}, std::pair{tf_channel_, &tf}})
    if (auto it = subs_of.find(c); !data->empty() && it != subs_of.end())
      for (std::uint32_t sub : it->second)
        out.binary(message_data(sub, t, *data));
}

// The components as fb-web's page has them (fb/registry's schema: a components array, each entry
// the recording's fields and more), when they changed or, with again, to a new subscription.
void Session::send_registry(Out &out,
                            const std::map<std::uint32_t, std::vector<std::uint32_t>> &subs_of,
                            bool again) {
  auto it = subs_of.find(registry_channel_);
  auto [comps, version] = hub_.components();
  if (!registry_channel_ || it == subs_of.end() || comps.empty() ||
      (version == registry_version_ && !again))
    return;
  registry_version_ = version;
  for (std::uint32_t sub : it->second)
    out.binary(message_data(sub, wall_clock_ns(), comps));
}

void Session::send_log(Out &out,
                       const std::map<std::uint32_t, std::vector<std::uint32_t>> &subs_of) {
  auto it = subs_of.find(log_channel_);
  if (!log_channel_ || it == subs_of.end())
    return;
  log_seen_ = hub_.log_since(log_seen_, [&](const LogEntry &e) {
    for (std::uint32_t sub : it->second)
      out.binary(message_data(sub, e.wall_ns, e.foxglove));
  });
}

void Session::send_frame(Out &out) {
  if (!counted_)
    return;
  auto f = hub_.frame();
  if (!f || f->version <= frame_version_ || f->foxglove.empty())
    return;
  frame_version_ = f->version;
  for (auto &[sub, chan] : subs_)
    if (const std::string *topic = ch_.topic_of(chan); topic && *topic == camera_)
      out.binary(message_data(sub, f->capture_ns + hub_.epoch_offset_ns(), f->foxglove));
}

bool Session::wants_frames() const {
  for (auto &[sub, chan] : subs_)
    if (const std::string *topic = ch_.topic_of(chan); topic && *topic == camera_)
      return true;
  return false;
}

void Session::on_text(std::string_view s, Out &out) {
  json j = json::parse(s, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j["op"].is_string())
    return out.text(status(2, "expected a JSON object with an \"op\""));
  std::string op = j["op"];
  if (op == "subscribe")
    subscribe(j, out);
  else if (op == "unsubscribe")
    unsubscribe(j);
  else if (op == "advertise")
    client_advertise(j, out);
  else if (op == "unadvertise") {
    if (j["channelIds"].is_array())
      for (auto &id : j["channelIds"])
        if (id.is_number_unsigned())
          published_.erase(id.get<std::uint32_t>());
  } else
    out.text(status(1, "fb-web does not support \"" + op + "\""));
  bool want = wants_frames();
  if (want != counted_) {
    hub_.want_foxglove_frames += want ? 1 : -1;
    counted_ = want;
  }
}

void Session::subscribe(const json &j, Out &out) {
  if (!field(j, "subscriptions").is_array())
    return out.text(status(2, "subscribe: expected \"subscriptions\": [{id, channelId}]"));
  for (auto &s : field(j, "subscriptions")) {
    if (!s.is_object() || !field(s, "id").is_number_unsigned() ||
        !field(s, "channelId").is_number_unsigned()) {
      out.text(status(2, "subscribe: expected {id, channelId} with unsigned integers"));
      continue;
    }
    auto chan = field(s, "channelId").get<std::uint32_t>();
    const std::string *topic = ch_.topic_of(chan);
    if (!topic || !advertised_.count(chan)) {
      out.text(status(2, "subscribe: no channel " + std::to_string(chan)));
      continue;
    }
    auto sub = field(s, "id").get<std::uint32_t>();
    subs_[sub] = chan;
    // The latest value at once: a state that rarely changes is seen without waiting for it.
    const bool pose = advertised_[chan] == msg::kPoseInFrame;
    hub_.with_var(pose ? topic->substr(0, topic->size() - 5) : *topic, [&](const Var &v) {
      const std::string &data = pose ? v.pose : v.type == Type::blob ? v.blob_json : v.json;
      if (!data.empty())
        out.binary(message_data(sub, v.stamp_ns + hub_.epoch_offset_ns(), data));
    });
    if (chan == registry_channel_)
      send_registry(out, {{chan, {sub}}}, true);
    if (chan == scene_channel_ || chan == tf_channel_)
      send_scene(out, {{chan, {sub}}}, std::uint64_t(wall_clock_ns()), true);
  }
  if (wants_frames())
    frame_version_ = 0; // the camera's latest frame too
}

void Session::unsubscribe(const json &j) {
  if (field(j, "subscriptionIds").is_array())
    for (auto &id : field(j, "subscriptionIds"))
      if (id.is_number_unsigned())
        subs_.erase(id.get<std::uint32_t>());
}

void Session::client_advertise(const json &j, Out &out) {
  if (allow_.empty())
    return out.text(status(2, "fb-web on '" + bb_name_ +
                                  "' is read-only: client publishing needs --allow-write"));
  if (!field(j, "channels").is_array())
    return out.text(status(2, "advertise: expected \"channels\": [{id, topic, encoding}]"));
  for (auto &c : field(j, "channels")) {
    if (!c.is_object() || !field(c, "id").is_number_unsigned() || !field(c, "topic").is_string()) {
      out.text(status(2, "advertise: expected {id, topic, encoding, schemaName}"));
      continue;
    }
    std::string topic = field(c, "topic"), enc = field(c, "encoding").is_string()
                                                     ? field(c, "encoding").get<std::string>()
                                                     : "";
    if (enc != "json") {
      out.text(status(2, "advertise '" + topic + "': fb-web takes json, not '" + enc + "'"));
      continue;
    }
    if (!allowed(allow_, topic)) {
      out.text(
          status(2, "fb-web on '" + bb_name_ + "' does not allow '" + topic + "' (--allow-write)"));
      continue;
    }
    published_[field(c, "id").get<std::uint32_t>()] = topic;
  }
}

void Session::on_binary(std::string_view b, Out &out) {
  if (b.empty())
    return;
  char op = b[0];
  b.remove_prefix(1);
  if (op == 1)
    return client_publish(b, out);
  if (op == 2)
    return service_call(b, out);
  out.text(status(2, "unknown binary opcode " + std::to_string(int(op))));
}

// {"value": V} (fb-record's message) or a bare V, written as the variable's type.
void Session::client_publish(std::string_view b, Out &out) {
  std::uint32_t chan = 0;
  if (!get32(b, chan))
    return out.text(status(2, "message data: too short"));
  auto it = published_.find(chan);
  if (it == published_.end())
    return out.text(status(2, "message data on channel " + std::to_string(chan) +
                                  ", which this client did not advertise (or was refused)"));
  json v = json::parse(b, nullptr, false);
  if (v.is_discarded())
    return out.text(status(2, "message on '" + it->second + "': expected JSON"));
  if (v.is_object() && v.contains("value"))
    v = v["value"];
  json cmd = {{"verb", "set"}, {"name", it->second}, {"value", v}};
  Reply r = steer(hub_.bb(), allow_, bb_name_, cmd.dump());
  if (!r.ok)
    out.text(status(2, "set " + it->second + ": " + r.message));
}

void Session::service_call(std::string_view b, Out &out) {
  std::uint32_t service = 0, call = 0, enc_len = 0;
  if (!get32(b, service) || !get32(b, call) || !get32(b, enc_len) || enc_len > b.size())
    return out.text(status(2, "service call: too short"));
  std::string enc(b.substr(0, enc_len));
  b.remove_prefix(enc_len);
  auto failure = [&](const std::string &m) {
    out.text(
        json{{"op", "serviceCallFailure"}, {"serviceId", service}, {"callId", call}, {"message", m}}
            .dump(-1, ' ', false, json::error_handler_t::replace));
  };
  if (service != kSteerService || allow_.empty())
    return failure("no service " + std::to_string(service));
  if (enc != "json")
    return failure("fb/steer takes json, not '" + enc + "'");
  out.steer(call, std::string(b));
}

std::string Session::response(std::uint32_t call_id, const std::string &reply_json) {
  std::string b;
  b.push_back(char(3));
  put32(b, kSteerService);
  put32(b, call_id);
  put32(b, 4);
  b += "json";
  b += reply_json;
  return b;
}

} // namespace fb::web::fox
