// Simbody 3.7 (Debian): C++17 and -UNDEBUG, see ../shared/notes/simbody-3.7.md.
#include "nao_world.hpp"

#include "field.hpp"
#include "nao_parts.hpp"

#include <algorithm>
#include <cmath>

#include "fb/nao/io.hpp"

using namespace SimTK;

namespace fb::sim {

namespace {

using nao::v6::J;
using nao::v6::kJoints;

double clampc(double v, double lo, double hi, long &count) {
  if (v < lo || v > hi) {
    ++count;
    return std::clamp(v, lo, hi);
  }
  return v;
}

} // namespace

struct NaoWorld::Impl {
  WorldConfig cfg;
  MultibodySystem system;
  SimbodyMatterSubsystem matter{system};
  GeneralForceSubsystem forces{system};
  ContactTrackerSubsystem tracker{system};
  CompliantContactSubsystem contact{system, tracker};
  Force::DiscreteForces pushes{forces, matter};
  double push_forward = 0, push_left = 0, push_until = -1; // s of sim time
  MobilizedBody::Free ball;
  NaoBody body;
  std::unique_ptr<Integrator> integ;
  std::unique_ptr<TimeStepper> ts;
  // Commands as the session last gave them (pending) and as the servos run them (taken each
  // cycle by the Cycle event, so the physics sees one value per cycle as a LoLA robot does).
  nao::JointVector pending_pos{}, pending_stiff{};
  double yaw_rate = 0, pitch_rate = 0;
  double yaw_target = 0, yaw_speed = 0, pitch_target = 0, pitch_speed = 0;
  long clamped = 0;
  long last_cycle = -1; // the cycle whose commands the servos run

  // One LoLA cycle: the head's setpoints move as its commands say (within its speed and range),
  // every other joint's becomes its pending command.
  void cycle() {
    const double dt = nao::kCycle;
    ServoCommands &sc = body.servo->commands();
    double &yaw = pending_pos[nao::v6::index(J::HeadYaw)];
    double &pitch = pending_pos[nao::v6::index(J::HeadPitch)];
    if (head_mode != HeadMode::joints) {
      double yr = yaw_rate, pr = pitch_rate;
      if (head_mode == HeadMode::target) {
        yr = std::clamp((yaw_target - yaw) / dt, -yaw_speed * nao::kHeadYawMaxSpeed,
                        yaw_speed * nao::kHeadYawMaxSpeed);
        pr = std::clamp((pitch_target - pitch) / dt, -pitch_speed * nao::kHeadPitchMaxSpeed,
                        pitch_speed * nao::kHeadPitchMaxSpeed);
      }
      yaw = std::clamp(yaw + yr * dt, nao::kHeadYawMin, nao::kHeadYawMax);
      pitch = std::clamp(pitch + pr * dt, nao::kHeadPitchMin, nao::kHeadPitchMax);
    }
    for (std::size_t i = 0; i < kJoints; ++i) {
      sc.position[i] = pending_pos[i];
      sc.stiffness[i] = pending_stiff[i];
    }
    body.hands_cycle(dt);
  }
  // A push runs from cycle to cycle, in the torso's heading frame as it is at each cycle.
  void push_cycle(State &s) {
    const MobilizedBody &torso = body.mobod[nao::v6::kTorso];
    if (s.getTime() >= push_until) {
      if (push_until >= 0)
        pushes.clearAllBodyForces(s), push_until = -1;
      return;
    }
    system.realize(s, Stage::Position);
    const Vec3 x = torso.getBodyRotation(s).x();
    const double h = std::atan2(x[1], x[0]);
    const Vec3 f(push_forward * std::cos(h) - push_left * std::sin(h),
                 push_forward * std::sin(h) + push_left * std::cos(h), 0);
    pushes.setOneBodyForce(s, torso, SpatialVec(Vec3(0), f));
  }

  enum class HeadMode { velocity, target, joints } head_mode = HeadMode::velocity;
};

NaoWorld::NaoWorld(const WorldConfig &c) : impl_(std::make_unique<Impl>()) {
  Impl &w = *impl_;
  w.cfg = c;
  w.contact.setTransitionVelocity(0.05);
  ContactCliqueId robot_clique = ContactSurface::createNewContactClique();
  w.ball = add_field_and_ball(w.matter, w.forces, robot_clique, c);
  w.body.build(w.matter, w.forces, robot_clique);
  w.pending_pos = nao::kStandPosture;
  w.pending_pos[nao::v6::index(J::HeadYaw)] =
      std::clamp(c.head_yaw, nao::kHeadYawMin, nao::kHeadYawMax);
  w.pending_pos[nao::v6::index(J::HeadPitch)] =
      std::clamp(c.head_pitch, nao::kHeadPitchMin, nao::kHeadPitchMax);
  w.pending_stiff.fill(1.0);
  w.system.realizeTopology();
  State s = w.system.getDefaultState();
  w.body.stand(s, w.system, w.pending_pos, c.robot.x, c.robot.y, c.robot.theta);
  place_ball(s, w.ball, c);
  // Semi-explicit Euler with error control: the stiff parts (contact, servos on light solids)
  // set its steps, and it takes about half the evaluations of Runge-Kutta-Merson for the same
  // accuracy here (README, "The articulated Nao": the measured choices).
  w.integ = std::make_unique<SemiExplicitEuler2Integrator>(w.system);
  w.integ->setAccuracy(1e-3);
  w.integ->setAllowInterpolation(false); // it stops at each cycle: the commands change there
  w.ts = std::make_unique<TimeStepper>(w.system, *w.integ);
  w.ts->initialize(s);
}

NaoWorld::~NaoWorld() = default;

void NaoWorld::set_joints(const nao::JointVector &position, const nao::JointVector &stiffness,
                          bool head) {
  Impl &w = *impl_;
  for (std::size_t i = head ? 0 : 2; i < kJoints; ++i) { // LoLA's order: the head's two first
    const auto &spec = nao::v6::kJointSpecs[i];
    if (std::isnan(position[i]) || std::isnan(stiffness[i])) {
      ++w.clamped;
      continue;
    }
    w.pending_pos[i] = clampc(position[i], spec.min, spec.max, w.clamped);
    w.pending_stiff[i] = clampc(stiffness[i], 0.0, 1.0, w.clamped);
  }
  if (head)
    w.head_mode = Impl::HeadMode::joints;
}

void NaoWorld::count_refused() {
  ++impl_->clamped;
}

nao::JointVector NaoWorld::joint_positions() const {
  return impl_->body.positions(impl_->integ->getState(), true);
}

nao::JointVector NaoWorld::joint_commands() const {
  return impl_->body.servo->commands().position;
}

NaoImu NaoWorld::imu() const {
  const State &s = impl_->integ->getState();
  impl_->system.realize(s, Stage::Acceleration);
  return impl_->body.imu(s);
}

std::array<double, 8> NaoWorld::fsr() const {
  const State &s = impl_->integ->getState();
  impl_->system.realize(s, Stage::Velocity);
  return impl_->body.ground->fsr(s);
}

double NaoWorld::right_hip_yaw_pitch() const {
  return impl_->body.mobod[impl_->body.coupled].getOneQ(impl_->integ->getState(),
                                                        MobilizerQIndex(0));
}

double NaoWorld::torso_height() const {
  const State &s = impl_->integ->getState();
  impl_->system.realize(s, Stage::Position);
  return impl_->body.mobod[nao::v6::kTorso].getBodyOriginLocation(s)[2];
}

double NaoWorld::total_mass() const {
  const State &s = impl_->integ->getState();
  impl_->system.realize(s, Stage::Position);
  return impl_->body.mass(s);
}

void NaoWorld::push(double forward, double left, double duration) {
  Impl &w = *impl_;
  if (!std::isfinite(forward) || !std::isfinite(left) || !std::isfinite(duration)) {
    ++w.clamped;
    return;
  }
  w.push_forward = forward, w.push_left = left;
  w.push_until = time() + clampc(duration, 0, 1, w.clamped);
}

bool NaoWorld::torso_on_ground() const {
  const State &s = impl_->integ->getState();
  impl_->system.realize(s, Stage::Position);
  const GroundContact &g = *impl_->body.ground;
  return g.touches(s, int(nao::v6::kTorso)) || g.touches(s, int(nao::v6::kHead));
}

void NaoWorld::set_walk(double, double, double) {} // no walking engine drives the legs yet

void NaoWorld::set_head_velocity(double yaw_rate, double pitch_rate) {
  Impl &w = *impl_;
  w.head_mode = Impl::HeadMode::velocity;
  w.yaw_rate = clampc(std::isnan(yaw_rate) ? 0.0 : yaw_rate, -nao::kHeadYawMaxSpeed,
                      nao::kHeadYawMaxSpeed, w.clamped);
  w.pitch_rate = clampc(std::isnan(pitch_rate) ? 0.0 : pitch_rate, -nao::kHeadPitchMaxSpeed,
                        nao::kHeadPitchMaxSpeed, w.clamped);
}

void NaoWorld::set_head_target(double yaw, double yaw_speed, double pitch, double pitch_speed) {
  Impl &w = *impl_;
  w.head_mode = Impl::HeadMode::target;
  auto num = [](double v, double dflt) { return std::isnan(v) ? dflt : v; };
  w.yaw_target = clampc(num(yaw, 0), nao::kHeadYawMin, nao::kHeadYawMax, w.clamped);
  w.pitch_target = clampc(num(pitch, 0), nao::kHeadPitchMin, nao::kHeadPitchMax, w.clamped);
  w.yaw_speed = clampc(num(yaw_speed, 0), 0, 1, w.clamped);
  w.pitch_speed = clampc(num(pitch_speed, 0), 0, 1, w.clamped);
}

void NaoWorld::set_ball(const std::array<double, 2> *at, std::array<double, 2> v) {
  Impl &w = *impl_;
  State s = w.integ->getState();
  move_ball(w.system, s, w.ball, w.cfg, at, v);
  w.ts->initialize(s);
}

// Cycle by cycle: at each 12 ms boundary the servos take their commands (a LoLA robot's take
// one packet per cycle), then the integrator runs to the next. The commands reach the physics by
// invalidating the state's forces, not as an event: an event would restart the integrator's
// step size every cycle (measured: it then takes a third more steps).
void NaoWorld::advance_to(double t) {
  Impl &w = *impl_;
  while (time() < t - 1e-12) {
    const double now = time();
    const long k = std::lround(std::floor(now / nao::kCycle + 1e-6));
    if (k != w.last_cycle && now >= k * nao::kCycle - 1e-9) {
      w.cycle();
      w.last_cycle = k;
      w.push_cycle(w.integ->updAdvancedState());
      w.integ->updAdvancedState().invalidateAllCacheAtOrAbove(Stage::Dynamics);
    }
    w.ts->stepTo(std::min(t, double(k + 1) * nao::kCycle));
  }
}

double NaoWorld::time() const {
  return impl_->integ->getState().getTime();
}

Pose2 NaoWorld::robot() const {
  const State &s = impl_->integ->getState();
  impl_->system.realize(s, Stage::Position);
  const Transform &X = impl_->body.mobod[nao::v6::kTorso].getBodyTransform(s);
  const Vec3 x = X.R().x(); // the torso's forward axis, its heading over the ground
  return {X.p()[0], X.p()[1], std::atan2(x[1], x[0])};
}

std::array<double, 3> NaoWorld::robot_velocity() const {
  const State &s = impl_->integ->getState();
  impl_->system.realize(s, Stage::Velocity);
  const MobilizedBody &t = impl_->body.mobod[nao::v6::kTorso];
  Vec3 v = ~t.getBodyRotation(s) * t.getBodyOriginVelocity(s);
  Vec3 w = t.getBodyAngularVelocity(s);
  return {v[0], v[1], w[2]};
}

double NaoWorld::head_yaw() const {
  return joint_positions()[nao::v6::index(J::HeadYaw)];
}
double NaoWorld::head_pitch() const {
  return joint_positions()[nao::v6::index(J::HeadPitch)];
}

Frame3 NaoWorld::head() const {
  const State &s = impl_->integ->getState();
  impl_->system.realize(s, Stage::Position);
  const Transform &X = impl_->body.mobod[nao::v6::kHead].getBodyTransform(s);
  return to_frame(X.R(), X.p());
}

std::array<double, 3> NaoWorld::ball() const {
  return ball_position(impl_->system, impl_->integ->getState(), impl_->ball);
}

std::array<double, 3> NaoWorld::ball_velocity() const {
  return sim::ball_velocity(impl_->system, impl_->integ->getState(), impl_->ball);
}

long NaoWorld::clamped() const {
  return impl_->clamped;
}
long NaoWorld::steps() const {
  return long(impl_->integ->getNumStepsTaken());
}

} // namespace fb::sim
