// fb-bridge --ros2: chosen variables as ROS 2 topics on the bridge's own Cyclone participant, as
// rmw_cyclonedds names and lays them out: topic rt/<blackboard>/<variable>, types from ROS 2's
// own .msg files (ros2/interfaces/, compiled by idlc after ros2/msg2idl.py) named
// pkg::msg::dds_::Name_, ROS 2's default QoS (reliable, volatile, keep-last 10). So `ros2 topic
// list`, rviz2, rqt or Foxglove's ROS 2 connection see /<blackboard>/<variable>.
//
//   float64 -> std_msgs/Float64        int64 -> std_msgs/Int64      bool -> std_msgs/Bool
//   string  -> std_msgs/String         vector -> std_msgs/Float64MultiArray
//   */odometry [x, y, theta] -> geometry_msgs/PoseStamped (frame "odom", yaw as a quaternion)
//   an image -> sensor_msgs/CompressedImage ("jpeg", --image jpeg) or sensor_msgs/Image (raw)
//
// A topic is made when its variable is first published. Its ROS 2 writes (not images) come back
// through the bridge's inbound checks like any peer's: only names --allow-write permits land.
// A name ROS 2 cannot spell (a token starting with a digit, a '-' or '.') is left out, said once.
#pragma once

#include <dds/dds.h>

#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "transport.hpp"

namespace fb::bridge {

class Ros2Topics {
public:
  // in: where ROS 2's writes go (the bridge's inbound path); called on Cyclone's threads.
  Ros2Topics(dds_entity_t participant, std::string blackboard, std::vector<std::string> globs,
             std::function<void(const VariableSample &)> in);
  Ros2Topics(const Ros2Topics &) = delete;
  Ros2Topics &operator=(const Ros2Topics &) = delete;
  bool wanted(const std::string &name) const;
  void publish(const VariableSample &s); // the ROS 2 message of s, if its kind has one

  enum class Kind { none, f64, i64, boolean, text, array, pose, image, jpeg };
  // rt/<blackboard>/<name>, or "" when ROS 2 cannot spell it.
  static std::string topic_name(const std::string &blackboard, const std::string &name);
  static Kind kind_of(const VariableSample &s);

private:
  struct Topic {
    Kind kind = Kind::none;
    dds_entity_t writer = 0, reader = 0;
    std::uint64_t seq_in = 0; // ROS 2 has no seq: ours, per topic
    std::string name;
  };
  Topic *topic(const VariableSample &s);
  static void on_data(dds_entity_t reader, void *self);
  void take(dds_entity_t reader);

  dds_entity_t participant_;
  std::string bb_;
  std::vector<std::string> globs_;
  std::function<void(const VariableSample &)> in_;
  std::mutex mu_;
  std::map<std::string, Topic> topics_; // by variable name
};

} // namespace fb::bridge
