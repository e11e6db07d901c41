// The simulated world: field, ball and Nao as a Simbody 3.7 multibody system. The torso moves on
// the plane as the walk model commands (prescribed motion: the robot follows its commands exactly
// and pushes the ball with its shins by contact); the head joints are kinematic with the Nao's
// limits and speeds; the ball rolls in compliant contact with rolling resistance, so it stops.
// This header has no Simbody (nor Eigen: SimTK's operator templates clash with Eigen's) in it:
// Simbody lives in world.cpp, built as C++17 without NDEBUG.
#pragma once

#include <array>
#include <cmath>
#include <memory>

#include "plant.hpp"

namespace fb::sim {

// Nao-like walk (documented defaults; configurable). Fractions in [-1,1] scale the maxima.
struct WalkLimits {
  double vx_max = 0.15; // m/s forward (NAOqi: ~0.1-0.17)
  double vy_max = 0.08; // m/s sideways
  double w_max = 0.8;   // rad/s turning in place
  double a_lin = 0.4;   // m/s^2 to reach a new speed
  double a_ang = 2.0;   // rad/s^2
};

// How a rolling ball slows on the carpet (Hunt-Crossley contact alone never stops it): a constant
// deceleration smoothed near rest, plus viscous drag. fb-eval's oracle rolls the ball by it too.
struct BallRolling {
  double decel = 0.4;   // m/s^2
  double smooth = 0.02; // m/s: the deceleration is decel * tanh(speed / smooth)
  double drag = 0.3;    // 1/s
  double slowdown(double speed) const { return decel * std::tanh(speed / smooth) + drag * speed; }
};

struct WorldConfig {
  Pose2 robot;
  double head_yaw = 0, head_pitch = 0.3;
  std::array<double, 2> ball{1.0, 0.0}, ball_velocity{0.0, 0.0};
  double ball_radius = 0.0325, ball_mass = 0.055;
  WalkLimits walk;
  BallRolling rolling;
  double control_dt = 0.01; // the walk model and head servo update period, s
  Model model = Model::planar;
};

class World final : public Plant {
public:
  explicit World(const WorldConfig &c);
  ~World();
  World(const World &) = delete;
  World &operator=(const World &) = delete;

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
  Frame3 head() const override; // the neck 0.43 m over the torso's ground point
  std::array<double, 3> ball() const override;
  std::array<double, 3> ball_velocity() const override;
  long clamped() const override;
  long steps() const override;

  struct Impl;

private:
  std::unique_ptr<Impl> impl_;
};

} // namespace fb::sim
