// fb-lola's work in one LoLA cycle, without the socket: a sensor packet into the joint-level
// contract (fb/nao/joints.hpp, fb/nao/io.hpp), then the commands on the blackboard into the packet
// that goes back, by the same rules as the simulator's backend:
// - Joints/command and Joints/stiffness older than the command timeout (or never written) are the
//   standing posture at full stiffness (a Nao whose motion stopped stands; a limp one falls). A
//   position command alone runs at full stiffness; a stiffness alone keeps the last positions.
// - The head is the Head's while a HeadYaw/HeadPitch velocity or target is younger than the
//   timeout: a velocity moves the head joints' command by velocity x cycle, a target at its speed
//   (a fraction of the joint's maximum); the last written of the two decides. Otherwise the head
//   joints are Joints/command's first two entries.
// - A vector of another length or with a NaN is refused (LoLA/refused) and the last good command
//   stays; entries past a joint's range (stiffness past [0, 1]) are clamped (LoLA/clamped).
// fb-lola's own state: LoLA/connected, LoLA/cycles (packets taken), LoLA/rejected (packets
// refused: not LoLA's layout), LoLA/reconnects, LoLA/stale_stops.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "fb/blackboard.hpp"
#include "fb/nao/joints.hpp"
#include "fb/nao/lola.hpp"

namespace fb::nao::lola {

struct BackendOptions {
  double command_timeout = 0.5; // s of blackboard time: an older command counts as its safe value
};

class Backend {
public:
  // Declares every variable and the actuators (legs, head, body: guarded before any component
  // registers). An error names the variable that could not be declared.
  static Result<Backend> make(Blackboard &bb, const BackendOptions &o);
  // One cycle: the sensors written, each quantity at once; the commands that go back.
  Commands cycle(const Sensors &s);
  void connected(bool yes);
  void rejected(); // a packet that is not LoLA's: counted
  void reconnected();
  std::uint64_t write_errors() const { return write_errors_; }

private:
  struct In {
    Handle h;
    std::uint64_t seq = 0; // the last write acted on
  };
  Backend(Blackboard &bb, const BackendOptions &o);
  Status declare();
  void publish(const Sensors &s);
  void body(const Sensors &s, Commands &c);
  void head(const Sensors &s, Commands &c);
  bool stale(Handle h);
  bool fresh(In &in);
  template <class T> void put(Handle h, const T &v) {
    if (!bb_->write(h, v))
      ++write_errors_;
  }
  void count(Handle h, std::int64_t &n) { put(h, ++n); }

  Blackboard *bb_;
  BackendOptions o_;
  std::uint64_t stale_ns_;
  Handle pos_, each_[v6::kJoints], current_, temp_, gyro_, accel_, angles_, fsr_l_, fsr_r_, cycle_,
      battery_, yaw_pos_, pitch_pos_, synchro_;
  Handle cmd_, stiff_;
  In yaw_v_, pitch_v_, yaw_t_, pitch_t_;
  Handle yaw_s_, pitch_s_;
  Handle connected_, cycles_, rejected_, reconnects_, stale_stops_, refused_, clamped_;
  std::int64_t n_cycles_ = 0, n_rejected_ = 0, n_reconnects_ = 0, n_stale_ = 0, n_refused_ = 0,
               n_clamped_ = 0;
  JointVector position_ = kStandPosture, stiffness_{}; // the last command sent
  bool stood_ = true;                                  // the standing posture is what goes out
  bool head_mine_ = false, by_target_ = false;         // the Head's; by target or by velocity
  std::array<double, 2> head_{};                       // the head joints' command, rad
  std::uint64_t write_errors_ = 0;
};

} // namespace fb::nao::lola
