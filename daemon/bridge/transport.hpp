// The seam between fb-bridge's logic and DDS. The bridge (bridge.hpp) speaks in these plain
// samples, one per topic of followball.idl; a Transport carries them. The real one is Cyclone DDS
// (cyclone_transport.hpp); the unit tests use one in memory, so the bridge's rules (what goes
// out, what may come in, how commands are answered) are tested without a network.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "fb/activation.hpp"
#include "fb/types.hpp"

namespace fb::bridge {

// An image or other blob as it travels: the header's fields, how the bytes are encoded ("raw" or
// "jpeg") and the bytes, which the sample does not own (a chunk, an encoder's buffer, or the
// transport's receive buffer, valid for the call).
struct BlobSample {
  std::uint32_t width = 0, height = 0, stride = 0, format = 0;
  std::string encoding;
  std::uint64_t capture_ns = 0, frame = 0;
  const std::uint8_t *data = nullptr;
  std::size_t size = 0;
};

// fb_variable_state / fb_variable_stream.
struct VariableSample {
  std::string blackboard, name; // the key: where it was written, and what
  std::string origin;           // the bridge that published it (echo suppression)
  std::string writer;
  std::int32_t writer_pid = 0;
  std::uint64_t seq = 0, stamp_ns = 0;
  Value value;                    // scalars, strings, vectors; none for a blob
  std::optional<BlobSample> blob; // a blob (for a snapshot: the header only, encoding "none")
  bool malformed = false;         // in: a value the blackboard has no type for
  bool from_ros2 = false;         // in: a ROS 2 node's write (fb-bridge --ros2 chose its name)
};

// fb_component: one component of a blackboard.
struct ComponentSample {
  std::string blackboard, name, origin;
  ComponentState state = ComponentState::not_running; // not_running: gone
  std::int32_t pid = 0;
  bool alive = false;
  double freq_hz = 0;
  std::vector<std::string> actuators;
  std::vector<std::pair<std::string, bool>> holders; // name, is a component
  std::uint64_t activations = 0;
  std::string contract;
};

// fb_bridge: a bridge's own health.
struct BridgeSample {
  std::string origin, blackboard, host;
  std::int32_t pid = 0;
  std::uint64_t started_ns = 0, published = 0, received = 0, rejected = 0;
  std::uint32_t components = 0;
  std::vector<std::string> allow_write;
};

// A peer bridge as last seen: alive until its liveliness is lost.
struct Peer {
  std::string origin, blackboard;
  bool alive = false;
};

// The command verbs of followball.idl, in its order.
enum class Verb : int { set, activate, deactivate, modulate, connect, disconnect, snapshot };
inline constexpr int kVerbCount = 7;

struct CommandSample {
  std::string blackboard, from; // the target bridge's blackboard; the requester
  std::uint64_t id = 0;
  int verb = 0; // a Verb, or what a peer sent (answered as unknown)
  std::string name, name2;
  Value value; // set; none if it carried none the blackboard has a type for
  std::vector<std::pair<std::string, double>> params;
  double gain = 1, offset = 0;
};

struct ReplySample {
  std::string from, blackboard;
  std::uint64_t id = 0;
  int code = 0; // fbctl's exit status
  std::string message;
  std::vector<VariableSample> variables; // snapshot
};

class Transport {
public:
  virtual ~Transport() = default;
  // Out. state: the reliable, late-joiner topic (fb_variable_state), else the best-effort stream.
  // A blob's bytes are read during the call only.
  virtual bool publish(const VariableSample &s, bool state) = 0;
  virtual void retire(const VariableSample &key, bool state) = 0; // disposes the instance
  virtual void publish_component(const ComponentSample &s) = 0;
  virtual void retire_component(const std::string &blackboard, const std::string &name) = 0;
  virtual void publish_bridge(const BridgeSample &s) = 0;
  virtual void withdraw_bridge(const BridgeSample &s) = 0; // at exit: peers see it go at once
  virtual void reply(const ReplySample &r) = 0;
  // In. f is called on the transport's own threads, maybe several at once, from start() on; it
  // must not block. Set it before start().
  virtual void on_variable(std::function<void(const VariableSample &)> f) = 0;
  virtual void start() = 0;
  // Waits up to `wait` for commands; returns those that came.
  virtual std::vector<CommandSample> take_commands(std::chrono::milliseconds wait) = 0;
  virtual std::vector<Peer> peers() = 0;
  // Samples the transport could not decode so far (a hostile or broken peer); last: its reason.
  virtual std::uint64_t undecodable(std::string &last) = 0;
};

} // namespace fb::bridge
