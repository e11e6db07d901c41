// The articulated Nao V6 in Simbody 3.7: 25 solids from fb/nao/nao_v6.hpp on pin joints (the torso
// free), the right hip's yaw-pitch joint coupled to the left one's (one motor drives both), a
// position servo per joint with the Nao's stiffness, torque and speed limits, joint friction and
// end stops, compliant contact of soles, knees, hands, torso and head with the ground, and of feet
// and shins with the ball. Sensors as LoLA reports them: joint positions (encoder steps), IMU,
// the eight FSRs. The field and the ball are the planar World's (world.hpp).
// Simbody lives in nao_world.cpp (C++17 without NDEBUG), not here.
#pragma once

#include <memory>

#include "fb/nao/joints.hpp"
#include "world.hpp"

namespace fb::sim {

struct NaoImu {
  std::array<double, 3> gyroscope{}, accelerometer{};
  std::array<double, 2> angles{}; // roll, pitch
};

class NaoWorld final : public Plant {
public:
  // The robot stands in c.robot's pose, feet flat on the ground, in the standing posture with the
  // head at c.head_yaw / c.head_pitch; c.walk is not used (no walking engine yet).
  explicit NaoWorld(const WorldConfig &c);
  ~NaoWorld() override;
  NaoWorld(const NaoWorld &) = delete;
  NaoWorld &operator=(const NaoWorld &) = delete;

  // Where each joint's servo should go and the fraction of its torque it may use, taken at the next
  // cycle; with head false, the head's two entries are left to set_head_velocity/target. Entries
  // out of range are clamped and counted; a joint with a NaN keeps its last command (counted).
  void set_joints(const nao::JointVector &position, const nao::JointVector &stiffness, bool head);
  void count_refused(); // a command the session could not take (sim/clamped counts it)
  nao::JointVector joint_positions() const; // measured: encoder steps (fb/nao/nao_v6.hpp)
  nao::JointVector joint_commands() const;  // as the servos take them (the head's included)
  NaoImu imu() const;
  std::array<double, 8> fsr() const;  // kg, LoLA's order (left foot's four, then the right's)
  double torso_height() const;        // the torso frame's origin over the ground, m
  double right_hip_yaw_pitch() const; // rad: the joint LHipYawPitch's motor drives too
  double total_mass() const;          // kg, as the multibody system has it
  // A push: force (N) on the torso's origin for duration s from the next cycle on, horizontal, in
  // the torso's heading frame (forward, left). Its impulse is force times duration.
  void push(double forward, double left, double duration);
  bool torso_on_ground() const; // the torso or the head touches the ground: the fall's impact

  // Plant. set_walk does nothing: nothing walks until a walking engine drives the joints.
  void set_walk(double fx, double fy, double fw) override;
  void set_head_velocity(double yaw_rate, double pitch_rate) override;
  void set_head_target(double yaw, double yaw_speed, double pitch, double pitch_speed) override;
  void set_ball(const std::array<double, 2> *at, std::array<double, 2> v) override;
  void advance_to(double t) override;
  double time() const override;
  Pose2 robot() const override;
  std::array<double, 3> robot_velocity() const override;
  double head_yaw() const override;
  double head_pitch() const override;
  Frame3 head() const override;
  std::array<double, 3> ball() const override;
  std::array<double, 3> ball_velocity() const override;
  long clamped() const override;
  long steps() const override;

  struct Impl;

private:
  std::unique_ptr<Impl> impl_;
};

} // namespace fb::sim
