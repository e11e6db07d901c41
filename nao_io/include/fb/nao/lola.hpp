// LoLA, the Nao V6's low-level interface: a Unix stream socket (/tmp/robocup on the robot) that
// sends one MessagePack map of every sensor each cycle (kCycle, 12 ms) and takes one map of
// actuator values back. This is the packet layer only (no socket, no blackboard): what the keys
// are, how long each array is, in which order, and the checks a packet from outside must pass
// before any of it is used. fb-lola (the robot's backend) decodes sensors and encodes commands;
// fb-sim --lola does the reverse.
//
// The layout, from the RoboCup teams' open LoLA code, which follows Aldebaran's "LoLA RoboCupper
// documentation" (not public): ros-sports/nao_lola (nao_lola_client: lola_enums.hpp "exactly as
// defined (and in the same order) as ... provided in the LoLA RoboCupper Official
// Documentation", msgpack_parser.cpp, msgpack_packer.cpp, test_msgpack_parser.cpp), B-Human's
// NaoProvider and the HULKs' LoLA backend, which agree. Joints are in LoLA's order
// (fb/nao/nao_v6.hpp: 25, no RHipYawPitch); floats are MessagePack float32 on the robot (any
// number is taken), RobotConfig is four strings.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "fb/nao/nao_v6.hpp"
#include "fb/result.hpp"

namespace fb::nao::lola {

// A sensor packet is ~900 bytes; anything past this is not LoLA (refused unread).
inline constexpr std::size_t kMaxPacket = 8192;

using Joints = std::array<float, v6::kJoints>;

// Sensors, robot -> us. Each array in LoLA's order (nao_lola's lola_enums.hpp).
struct Sensors {
  Joints position{}, stiffness{}, current{}, temperature{};
  std::array<std::int32_t, v6::kJoints> status{};
  std::array<float, 3> accelerometer{}; // m/s^2: X, Y, Z
  std::array<float, 3> gyroscope{};     // rad/s: X, Y, Z
  std::array<float, 2> angles{};        // rad: X (roll), Y (pitch)
  std::array<float, 8> fsr{};     // kg: LFoot FrontLeft, FrontRight, RearLeft, RearRight, RFoot ...
  std::array<float, 14> touch{};  // ChestBoard_Button, Head_Touch_Front/Middle/Rear, LFoot_Bumper_
                                  // Left/Right, LHand_Touch_Back/Left/Right, RFoot_Bumper_Left/
                                  // Right, RHand_Touch_Back/Left/Right
  std::array<float, 2> sonar{};   // m: Left, Right
  std::array<float, 4> battery{}; // Charge (0..1), Status, Current (A), Temperature (deg C)
  std::array<std::string, 4> robot_config; // Body_BodyId, Body_Version, Head_FullHeadId,
                                           // Head_Version
};

// Actuators, us -> robot.
struct Commands {
  Joints position{}, stiffness{};
  std::array<float, 3> chest{}, left_foot{}, right_foot{}; // RGB 0..1
  std::array<float, 10> left_ear{}, right_ear{};           // intensities
  std::array<float, 24> left_eye{}, right_eye{};           // 8 R, then 8 G, then 8 B
  std::array<float, 12> skull{};
  std::array<bool, 2> sonar{true, true}; // Left, Right emitters on
};

// One key of a packet: its name and array length (what the independent test checks against).
struct Key {
  const char *name;
  std::size_t length;
};
inline constexpr Key kSensorKeys[] = {
    {"Position", 25},     {"Stiffness", 25}, {"Current", 25},   {"Temperature", 25}, {"Status", 25},
    {"Accelerometer", 3}, {"Gyroscope", 3},  {"Angles", 2},     {"FSR", 8},          {"Touch", 14},
    {"Sonar", 2},         {"Battery", 4},    {"RobotConfig", 4}};
inline constexpr Key kCommandKeys[] = {
    {"Position", 25}, {"Stiffness", 25}, {"Chest", 3}, {"LEar", 10},  {"REar", 10}, {"LEye", 24},
    {"REye", 24},     {"LFoot", 3},      {"RFoot", 3}, {"Skull", 12}, {"Sonar", 2}};

std::vector<char> encode(const Sensors &s);
std::vector<char> encode(const Commands &c);
// A packet from outside: a map with every key of its table, each an array of the length the
// table says, of numbers (strings for RobotConfig, booleans for a command's Sonar), every number
// finite; other keys are ignored (a newer LoLA may add some). Error: one line naming the key and
// what was expected. Never throws, never allocates past kMaxPacket's worth.
Result<Sensors> decode_sensors(const char *data, std::size_t size);
Result<Commands> decode_commands(const char *data, std::size_t size);

// The socket is a byte stream: a read may end inside a packet or hold more than one (the robot
// writes one map per cycle, but nothing in a stream keeps that boundary). A Framer takes the bytes
// as they come and gives the whole packets back, one at a time.
class Framer {
public:
  enum class Next {
    packet, // `packet` holds one whole MessagePack object (valid until the next feed or next)
    more,   // nothing whole yet: feed more
    bad,    // not MessagePack within LoLA's limits, or kMaxPacket bytes without a whole one:
            // `why` says which; skipped up to where a map may begin (a packet behind is kept)
  };
  // The robot writes each packet at once, so its bytes arrive together: bytes pending longer
  // than kPartialNs when more come were a truncated packet. feed drops them then and says so
  // (the caller counts a refusal), and the packet that follows is read whole.
  static constexpr std::int64_t kPartialNs = 5'000'000;
  bool feed(const char *data, std::size_t size, std::int64_t now_ns);
  Next next(std::string_view &packet, std::string &why);
  std::size_t pending() const { return buf_.size() - at_; }

private:
  void resync();
  std::vector<char> buf_;
  std::size_t at_ = 0;         // where the next packet starts
  std::int64_t last_feed_ = 0; // when bytes last came
};

} // namespace fb::nao::lola
