// The field and the ball, as both models of the Nao have them (world.cpp, nao_world.cpp): a
// ground half-space, and a ball in compliant contact with it that slows as BallRolling says.
// Includes Simbody: only for the C++17 -UNDEBUG translation units of this folder.
#pragma once

#include <Simbody.h>

#include "world.hpp"

namespace fb::sim {

// The contact material of the ground, the ball and the robot's ball-touching surfaces.
inline SimTK::ContactMaterial field_material() {
  return SimTK::ContactMaterial(1e6, 0.5, 0.8, 0.6, 0);
}

// BallRolling (world.hpp) while the ball touches the ground, and a little spin damping.
class RollingResistance : public SimTK::Force::Custom::Implementation {
public:
  RollingResistance(const SimTK::MobilizedBody &ball, double radius, double mass,
                    const BallRolling &k)
      : ball_(ball), r_(radius), m_(mass), k_(k) {}
  void calcForce(const SimTK::State &s, SimTK::Vector_<SimTK::SpatialVec> &body_forces,
                 SimTK::Vector_<SimTK::Vec3> &, SimTK::Vector &) const override {
    using namespace SimTK;
    Vec3 p = ball_.getBodyOriginLocation(s);
    if (p[2] > r_ + 2e-3)
      return;
    Vec3 v = ball_.getBodyOriginVelocity(s);
    Vec3 vh(v[0], v[1], 0);
    Real speed = vh.norm();
    Vec3 f(0);
    if (speed > 1e-9)
      f = -m_ * (k_.decel * std::tanh(speed / k_.smooth) * vh / speed + k_.drag * vh);
    Vec3 w = ball_.getBodyAngularVelocity(s);
    ball_.applyBodyForce(s, SpatialVec(-2e-5 * w, f), body_forces);
  }
  SimTK::Real calcPotentialEnergy(const SimTK::State &) const override { return 0; }

private:
  SimTK::MobilizedBody ball_;
  double r_, m_;
  BallRolling k_;
};

// Gravity, the ground (which the robot's clique does not touch through Simbody's contact) and
// the ball on its free mobilizer, slowed by RollingResistance.
inline SimTK::MobilizedBody::Free add_field_and_ball(SimTK::SimbodyMatterSubsystem &matter,
                                                     SimTK::GeneralForceSubsystem &forces,
                                                     SimTK::ContactCliqueId robot_clique,
                                                     const WorldConfig &c) {
  using namespace SimTK;
  const Force::Gravity gravity(forces, matter, -ZAxis, 9.81); // a handle: the subsystem owns it
  matter.Ground().updBody().addContactSurface(
      Transform(Rotation(Pi / 2, YAxis)),
      ContactSurface(ContactGeometry::HalfSpace(), field_material()).joinClique(robot_clique));
  const double R = c.ball_radius;
  Body::Rigid ball_body(MassProperties(c.ball_mass, Vec3(0), UnitInertia(2.0 / 3.0 * R * R)));
  ball_body.addContactSurface(Transform(),
                              ContactSurface(ContactGeometry::Sphere(R), field_material()));
  MobilizedBody::Free ball(matter.Ground(), Transform(), ball_body, Transform());
  const Force::Custom rolling(forces, new RollingResistance(ball, R, c.ball_mass, c.rolling));
  return ball;
}

// The ball where the scenario puts it, rolling (not sliding) at its initial velocity.
inline void place_ball(SimTK::State &s, const SimTK::MobilizedBody::Free &ball,
                       const WorldConfig &c) {
  using namespace SimTK;
  const double R = c.ball_radius;
  ball.setQToFitTranslation(s, Vec3(c.ball[0], c.ball[1], R - 1e-4));
  Vec3 v(c.ball_velocity[0], c.ball_velocity[1], 0);
  ball.setUToFitLinearVelocity(s, v);
  ball.setUToFitAngularVelocity(s, cross(Vec3(0, 0, 1), v) / R);
}

// A scenario event on a running world: the ball put at `at` (nullptr: where it lies) rolling at v;
// the caller re-initialises its time stepper from s (a state changed outside the integrator).
inline void move_ball(const SimTK::MultibodySystem &system, SimTK::State &s,
                      const SimTK::MobilizedBody::Free &ball, WorldConfig c,
                      const std::array<double, 2> *at, std::array<double, 2> v) {
  system.realize(s, SimTK::Stage::Position);
  const SimTK::Vec3 &p = ball.getBodyOriginLocation(s);
  c.ball = at ? *at : std::array<double, 2>{p[0], p[1]};
  c.ball_velocity = v;
  place_ball(s, ball, c);
}

// The ball as both worlds report it (their Plant::ball and ball_velocity).
inline std::array<double, 3> ball_position(const SimTK::MultibodySystem &system,
                                           const SimTK::State &s,
                                           const SimTK::MobilizedBody &ball) {
  system.realize(s, SimTK::Stage::Position);
  const SimTK::Vec3 &p = ball.getBodyOriginLocation(s);
  return {p[0], p[1], p[2]};
}
inline std::array<double, 3> ball_velocity(const SimTK::MultibodySystem &system,
                                           const SimTK::State &s,
                                           const SimTK::MobilizedBody &ball) {
  system.realize(s, SimTK::Stage::Velocity);
  const SimTK::Vec3 &v = ball.getBodyOriginVelocity(s);
  return {v[0], v[1], v[2]};
}

// A Simbody rotation and origin as the Plant's Frame3 (no Simbody beyond this folder).
inline Frame3 to_frame(const SimTK::Rotation &R, const SimTK::Vec3 &p) {
  Frame3 f;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      f.R[std::size_t(3) * std::size_t(i) + std::size_t(j)] = R[i][j];
    f.p[std::size_t(i)] = p[i];
  }
  return f;
}

} // namespace fb::sim
