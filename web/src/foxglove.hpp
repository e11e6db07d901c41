// The Foxglove WebSocket protocol (foxglove.websocket.v1) over the hub, transport-free: what one
// connection sends and how it answers what its client sends. Channels are the variables (JSON,
// fb-record's schemas), the camera (foxglove.CompressedImage), the log (fb/log, foxglove.Log),
// the registry (fb/registry), sim/robot/pose, sim/ball/pose (foxglove.PoseInFrame) and the 3D
// scene (fb/scene: foxglove.SceneUpdate; fb/tf: foxglove.FrameTransform field -> robot): the
// channels a recording has, with its epoch timestamps; a
// client may publish to a variable and call the service "fb/steer" (fb-web's steering command) only
// where --allow-write names it (the variable's name; the command's VERB:TARGET). Refusals are
// status messages.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "hub.hpp"
#include "out.hpp"

namespace fb::web::fox {

inline constexpr const char *kSubprotocol = "foxglove.websocket.v1";
inline constexpr std::uint32_t kSteerService = 1;

using fb::web::Out;

// Channel ids, shared by every connection: a variable keeps its id while it exists.
class Channels {
public:
  // The id of a variable shown as a channel (0: not one, e.g. a blob that is not the camera).
  std::uint32_t id_of(const Var &v, const std::string &camera);
  // The id of a channel that is no variable (the log), the same for every connection.
  std::uint32_t fixed(const std::string &topic);
  const std::string *topic_of(std::uint32_t id) const;

private:
  std::map<std::string, std::uint32_t> ids_;
  std::map<std::uint32_t, std::string> topics_;
  std::uint32_t next_ = 1;
};

class Session {
public:
  Session(Hub &hub, Channels &ch, std::vector<std::string> allow, std::string bb_name,
          std::string camera);
  ~Session();
  Session(const Session &) = delete;
  Session &operator=(const Session &) = delete;
  // serverInfo, and the services when steering is allowed at all.
  void open(Out &out);
  // Advertises new channels, unadvertises removed ones, and sends what changed on subscribed
  // ones (each channel's latest value once: a slow client gets fewer, newer messages).
  void flush(Out &out);
  void on_text(std::string_view s, Out &out);
  void on_binary(std::string_view b, Out &out);
  // The steering command's reply as the service's response (JSON {ok, code, message}).
  static std::string response(std::uint32_t call_id, const std::string &reply_json);
  bool wants_frames() const;

private:
  void subscribe(const nlohmann::json &j, Out &out);
  void unsubscribe(const nlohmann::json &j);
  void client_advertise(const nlohmann::json &j, Out &out);
  void client_publish(std::string_view b, Out &out);
  void service_call(std::string_view b, Out &out);
  void send_frame(Out &out);
  void send_log(Out &out, const std::map<std::uint32_t, std::vector<std::uint32_t>> &subs_of);
  void send_registry(Out &out, const std::map<std::uint32_t, std::vector<std::uint32_t>> &subs_of,
                     bool again);
  void send_scene(Out &out, const std::map<std::uint32_t, std::vector<std::uint32_t>> &subs_of,
                  std::uint64_t t, bool robot_moved);

  Hub &hub_;
  Channels &ch_;
  std::vector<std::string> allow_;
  std::string bb_name_, camera_;
  std::uint64_t seen_version_ = 0;
  std::map<std::uint32_t, std::uint16_t> advertised_; // channel -> schema id
  std::map<std::uint32_t, std::uint32_t> subs_;       // subscription -> channel
  std::uint64_t frame_version_ = 0;
  bool counted_ = false;                           // in hub_.want_foxglove_frames
  std::map<std::uint32_t, std::string> published_; // client channel -> variable
  std::uint32_t log_channel_ = 0, registry_channel_ = 0, scene_channel_ = 0, tf_channel_ = 0;
  std::uint64_t registry_version_ = 0;
  std::uint64_t log_seen_ = 0; // the hub's log index sent (on subscription: its kept lines)
};

// Status message JSON (level 0 info, 1 warning, 2 error).
std::string status(int level, const std::string &message);

} // namespace fb::web::fox
