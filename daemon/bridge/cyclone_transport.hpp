// The real Transport: Cyclone DDS, the six topics of followball.idl with their QoS (dds_link.hpp).
// Variables come in on Cyclone's receive thread (a listener): one thread wake less per hop, and
// taking one in never blocks. Commands, which may wait (an activation), are taken by the caller's
// thread (take_commands). A sample Cyclone cannot deserialise is dropped by Cyclone with only a
// log line; this transport counts those lines (undecodable).
#pragma once

#include <memory>
#include <mutex>

#include "dds_link.hpp"
#include "ros2.hpp"
#include "transport.hpp"

namespace fb::bridge {

class CycloneTransport : public Transport {
public:
  // The participant, topics, writers and the command reader; readers of variables are made by
  // start() if on_variable() was given. Error: the reason, for people.
  // ros2: the variables also published as ROS 2 topics of blackboard (ros2.hpp); none: none.
  // subscribe false: no readers of other bridges' variables (what is not wanted never travels).
  static Result<std::unique_ptr<CycloneTransport>> open(const dds::Options &o,
                                                        const std::string &blackboard = "",
                                                        std::vector<std::string> ros2 = {},
                                                        bool subscribe = true);
  ~CycloneTransport() override;

  bool publish(const VariableSample &s, bool state) override;
  void retire(const VariableSample &key, bool state) override;
  void publish_component(const ComponentSample &s) override;
  void retire_component(const std::string &blackboard, const std::string &name) override;
  void publish_bridge(const BridgeSample &s) override;
  void withdraw_bridge(const BridgeSample &s) override;
  void reply(const ReplySample &r) override;
  void on_variable(std::function<void(const VariableSample &)> f) override;
  void start() override;
  std::vector<CommandSample> take_commands(std::chrono::milliseconds wait) override;
  std::vector<Peer> peers() override;
  std::uint64_t undecodable(std::string &last) override;

private:
  CycloneTransport() = default;
  static void on_data(dds_entity_t reader, void *self);
  dds::Link link_;
  dds_entity_t w_state_ = 0, w_stream_ = 0, w_comp_ = 0, w_bridge_ = 0, w_reply_ = 0;
  dds_entity_t r_cmd_ = 0, r_bridge_ = 0, r_state_ = 0, r_stream_ = 0;
  dds_entity_t waitset_ = 0;
  std::function<void(const VariableSample &)> on_var_;
  std::unique_ptr<Ros2Topics> ros2_;
  bool subscribe_ = true;
  std::mutex bad_mu_; // written on Cyclone's threads
  std::uint64_t bad_ = 0;
  std::string bad_last_;
};

} // namespace fb::bridge
