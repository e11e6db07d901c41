// Simbody 3.7 (Debian): C++17 and -UNDEBUG, see ../shared/notes/simbody-3.7.md.
#include "world.hpp"

#include "field.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "fb/nao/io.hpp"

using namespace SimTK;

namespace fb::sim {

namespace {

double clampc(double v, double lo, double hi, long &count) {
  if (!(v >= lo)) { // also NaN
    ++count;
    return std::isnan(v) ? 0.0 : lo;
  }
  if (v > hi) {
    ++count;
    return hi;
  }
  return v;
}

double approach(double cur, double target, double max_step) {
  return cur + std::clamp(target - cur, -max_step, max_step);
}

} // namespace

struct World::Impl {
  WorldConfig cfg;
  MultibodySystem system;
  SimbodyMatterSubsystem matter{system};
  GeneralForceSubsystem forces{system};
  ContactTrackerSubsystem tracker{system};
  CompliantContactSubsystem contact{system, tracker};
  MobilizedBody::Free ball;
  MobilizedBody::Planar torso;
  std::optional<Motion::Steady> motion; // a handle: the mobilized body owns the motion itself
  std::unique_ptr<RungeKuttaMersonIntegrator> integ;
  std::unique_ptr<TimeStepper> ts;
  // Walk and head state (the control tick updates them).
  double cmd_fx = 0, cmd_fy = 0, cmd_fw = 0;
  double vx = 0, vy = 0, wz = 0; // body frame, as commanded through the acceleration limits
  bool head_velocity_mode = true;
  double yaw_rate_cmd = 0, pitch_rate_cmd = 0;
  double yaw_target = 0, yaw_speed = 0, pitch_target = 0, pitch_speed = 0;
  double yaw = 0, pitch = 0;
  long clamped = 0;

  void control(State &s) {
    const double dt = cfg.control_dt;
    const WalkLimits &w = cfg.walk;
    vx = approach(vx, cmd_fx * w.vx_max, w.a_lin * dt);
    vy = approach(vy, cmd_fy * w.vy_max, w.a_lin * dt);
    wz = approach(wz, cmd_fw * w.w_max, w.a_ang * dt);
    // Head: velocity or target mode, clamped to speed and range so no step ever leaves them.
    double yr, pr;
    if (head_velocity_mode) {
      yr = yaw_rate_cmd;
      pr = pitch_rate_cmd;
    } else {
      yr = std::clamp((yaw_target - yaw) / dt, -yaw_speed * nao::kHeadYawMaxSpeed,
                      yaw_speed * nao::kHeadYawMaxSpeed);
      pr = std::clamp((pitch_target - pitch) / dt, -pitch_speed * nao::kHeadPitchMaxSpeed,
                      pitch_speed * nao::kHeadPitchMaxSpeed);
    }
    yaw = std::clamp(yaw + yr * dt, nao::kHeadYawMin, nao::kHeadYawMax);
    pitch = std::clamp(pitch + pr * dt, nao::kHeadPitchMin, nao::kHeadPitchMax);
    // The Planar mobilizer's translational speeds are in the Ground frame: rotate.
    double th = torso.getOneQ(s, MobilizerQIndex(0));
    double gx = std::cos(th) * vx - std::sin(th) * vy, gy = std::sin(th) * vx + std::cos(th) * vy;
    motion->setOneRate(s, MobilizerUIndex(0), wz);
    motion->setOneRate(s, MobilizerUIndex(1), gx);
    motion->setOneRate(s, MobilizerUIndex(2), gy);
    // Error-controlled integrators need the state's speeds to agree with the prescription.
    torso.setOneU(s, MobilizerUIndex(0), wz);
    torso.setOneU(s, MobilizerUIndex(1), gx);
    torso.setOneU(s, MobilizerUIndex(2), gy);
  }
};

namespace {
class Controller : public PeriodicEventHandler {
public:
  Controller(World::Impl &w) : PeriodicEventHandler(w.cfg.control_dt), w_(w) {}
  void handleEvent(State &s, Real, bool &) const override {
    w_.system.realize(s, Stage::Position);
    w_.control(s);
  }

private:
  World::Impl &w_;
};
} // namespace

World::World(const WorldConfig &c) : impl_(std::make_unique<Impl>()) {
  Impl &w = *impl_;
  w.cfg = c;
  w.yaw = std::clamp(c.head_yaw, nao::kHeadYawMin, nao::kHeadYawMax);
  w.pitch = std::clamp(c.head_pitch, nao::kHeadPitchMin, nao::kHeadPitchMax);
  w.contact.setTransitionVelocity(0.05); // 0.01-0.05: smaller makes friction stiff and slow
  const ContactMaterial mat = field_material();
  ContactCliqueId robot_clique = ContactSurface::createNewContactClique();
  w.ball = add_field_and_ball(w.matter, w.forces, robot_clique, c);
  // Unit inertia about the body origin (the ground point), so it includes the 0.3 m to the COM.
  Body::Rigid torso_body(MassProperties(4.5, Vec3(0, 0, 0.3), UnitInertia(0.15, 0.15, 0.05)));
  // Shins: two spheres in front of the torso that push the ball (they never touch the ground).
  for (double side : {-0.05, 0.05})
    torso_body.addContactSurface(
        Transform(Vec3(0.06, side, 0.05)),
        ContactSurface(ContactGeometry::Sphere(0.04), mat).joinClique(robot_clique));
  w.torso = MobilizedBody::Planar(w.matter.Ground(), Transform(), torso_body, Transform());
  w.motion.emplace(w.torso, 0);
  w.system.addEventHandler(new Controller(w));
  w.system.realizeTopology();
  State s = w.system.getDefaultState();
  w.torso.setOneQ(s, MobilizerQIndex(0), c.robot.theta);
  w.torso.setOneQ(s, MobilizerQIndex(1), c.robot.x);
  w.torso.setOneQ(s, MobilizerQIndex(2), c.robot.y);
  place_ball(s, w.ball, c);
  w.integ = std::make_unique<RungeKuttaMersonIntegrator>(w.system);
  w.integ->setAccuracy(1e-3);
  w.ts = std::make_unique<TimeStepper>(w.system, *w.integ);
  w.ts->initialize(s);
}

World::~World() = default;

void World::set_walk(double fx, double fy, double fw) {
  impl_->cmd_fx = clampc(fx, -1, 1, impl_->clamped);
  impl_->cmd_fy = clampc(fy, -1, 1, impl_->clamped);
  impl_->cmd_fw = clampc(fw, -1, 1, impl_->clamped);
}

void World::set_head_velocity(double yaw_rate, double pitch_rate) {
  impl_->head_velocity_mode = true;
  impl_->yaw_rate_cmd =
      clampc(yaw_rate, -nao::kHeadYawMaxSpeed, nao::kHeadYawMaxSpeed, impl_->clamped);
  impl_->pitch_rate_cmd =
      clampc(pitch_rate, -nao::kHeadPitchMaxSpeed, nao::kHeadPitchMaxSpeed, impl_->clamped);
}

void World::set_head_target(double yaw, double yaw_speed, double pitch, double pitch_speed) {
  Impl &w = *impl_;
  w.head_velocity_mode = false;
  w.yaw_target = clampc(yaw, nao::kHeadYawMin, nao::kHeadYawMax, w.clamped);
  w.pitch_target = clampc(pitch, nao::kHeadPitchMin, nao::kHeadPitchMax, w.clamped);
  w.yaw_speed = clampc(yaw_speed, 0, 1, w.clamped);
  w.pitch_speed = clampc(pitch_speed, 0, 1, w.clamped);
}

void World::set_ball(const std::array<double, 2> *at, std::array<double, 2> v) {
  Impl &w = *impl_;
  State s = w.integ->getState();
  move_ball(w.system, s, w.ball, w.cfg, at, v);
  w.ts->initialize(s);
}

void World::advance_to(double t) {
  if (t > time())
    impl_->ts->stepTo(t);
}

double World::time() const {
  return impl_->integ->getState().getTime();
}

Pose2 World::robot() const {
  const State &s = impl_->integ->getState();
  return {impl_->torso.getOneQ(s, MobilizerQIndex(1)), impl_->torso.getOneQ(s, MobilizerQIndex(2)),
          impl_->torso.getOneQ(s, MobilizerQIndex(0))};
}

std::array<double, 3> World::robot_velocity() const {
  return {impl_->vx, impl_->vy, impl_->wz};
}
double World::head_yaw() const {
  return impl_->yaw;
}
double World::head_pitch() const {
  return impl_->pitch;
}

Frame3 World::head() const {
  const Pose2 r = robot();
  const Rotation R = Rotation(r.theta + impl_->yaw, ZAxis) * Rotation(impl_->pitch, YAxis);
  return to_frame(R, Vec3(r.x, r.y, nao::kNeckHeight));
}

std::array<double, 3> World::ball() const {
  return ball_position(impl_->system, impl_->integ->getState(), impl_->ball);
}

std::array<double, 3> World::ball_velocity() const {
  return sim::ball_velocity(impl_->system, impl_->integ->getState(), impl_->ball);
}

long World::clamped() const {
  return impl_->clamped;
}
long World::steps() const {
  return long(impl_->integ->getNumStepsTaken());
}

} // namespace fb::sim
