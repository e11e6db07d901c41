// What a session drives and reads, whichever model of the Nao stands behind it: the planar body
// (World, world.hpp: a rigid body on a prescribed walk, for sweeps) or the articulated Nao
// (NaoWorld, nao_world.hpp: 25 joints, motors, contact). No Simbody and no Eigen here (SimTK's
// operator templates clash with Eigen's): poses cross as plain arrays.
#pragma once

#include <array>
#include <string>

namespace fb::sim {

enum class Model { planar, nao };
// "planar" or "nao"; false for anything else.
bool parse_model(const std::string &s, Model &m);
const char *model_name(Model m);

struct Pose2 {
  double x = 0, y = 0, theta = 0;
};

// A rigid transform: rotation (row-major, columns are the frame's axes in the world) and origin.
struct Frame3 {
  std::array<double, 9> R{1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::array<double, 3> p{0, 0, 0};
};

class Plant {
public:
  virtual ~Plant() = default;
  // Commands, picked up at the next control tick. Out-of-range inputs are clamped and counted.
  virtual void set_walk(double fx, double fy, double fw) = 0;
  virtual void set_head_velocity(double yaw_rate, double pitch_rate) = 0;
  virtual void set_head_target(double yaw, double yaw_speed, double pitch, double pitch_speed) = 0;
  // The ball put at `at` (nullptr: where it lies) with velocity v (world frame, m/s), rolling: a
  // scenario event (the ball moved or kicked). The integration goes on from there.
  virtual void set_ball(const std::array<double, 2> *at, std::array<double, 2> v) = 0;
  // Integrates to time t (s); never goes back.
  virtual void advance_to(double t) = 0;
  virtual double time() const = 0;
  virtual Pose2 robot() const = 0;                          // the torso over the ground
  virtual std::array<double, 3> robot_velocity() const = 0; // body frame: vx, vy, wz
  virtual double head_yaw() const = 0;
  virtual double head_pitch() const = 0;
  virtual Frame3 head() const = 0; // the head (HeadPitch) link in the world: the cameras ride it
  virtual std::array<double, 3> ball() const = 0;
  virtual std::array<double, 3> ball_velocity() const = 0;
  virtual long clamped() const = 0;
  virtual long steps() const = 0; // integrator steps taken
};

} // namespace fb::sim
