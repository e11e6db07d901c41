// Simbody 3.7 (Debian): C++17 and -UNDEBUG, see ../shared/notes/simbody-3.7.md.
#include "nao_parts.hpp"

#include "field.hpp"

#include <algorithm>
#include <cmath>

using namespace SimTK;

namespace fb::sim {

namespace v6 = nao::v6;
using v6::J;

namespace {

Vec3 vec(const std::array<double, 3> &a) {
  return {a[0], a[1], a[2]};
}

// The solids' contact spheres against the ground: each sole's four corners (which are its FSRs),
// and what a falling Nao lands on (knees, elbows, hands, torso, head). Sizes are the shells'
// rough extents; the sole's corners are its outline around the ankle (Aldebaran's foot drawing).
std::vector<GroundContact::Sphere> ground_spheres() {
  std::vector<GroundContact::Sphere> s;
  const double r = 0.005, z = -v6::kFootHeight + r;
  // LoLA's FSR order: front left, front right, rear left, rear right; the outer edge is wider.
  const double front = 0.10, rear = -0.05, outer = 0.045, inner = 0.038;
  s.push_back({int(v6::kLFoot), Vec3(front, outer, z), r, 0});
  s.push_back({int(v6::kLFoot), Vec3(front, -inner, z), r, 1});
  s.push_back({int(v6::kLFoot), Vec3(rear, outer, z), r, 2});
  s.push_back({int(v6::kLFoot), Vec3(rear, -inner, z), r, 3});
  s.push_back({int(v6::kRFoot), Vec3(front, inner, z), r, 4});
  s.push_back({int(v6::kRFoot), Vec3(front, -outer, z), r, 5});
  s.push_back({int(v6::kRFoot), Vec3(rear, inner, z), r, 6});
  s.push_back({int(v6::kRFoot), Vec3(rear, -outer, z), r, 7});
  auto link = [](std::string_view n) {
    for (std::size_t i = 0; i < v6::kLinks.size(); ++i)
      if (v6::kLinks[i].name == n)
        return int(i);
    return -1;
  };
  for (double y : {-0.05, 0.05}) {
    s.push_back({int(v6::kTorso), Vec3(0.05, y, 0.10), 0.03, -1});
    s.push_back({int(v6::kTorso), Vec3(-0.05, y, 0.10), 0.03, -1});
    s.push_back({int(v6::kTorso), Vec3(0.03, y, -0.03), 0.03, -1});
    s.push_back({int(v6::kTorso), Vec3(-0.05, y, -0.03), 0.03, -1});
  }
  s.push_back({int(v6::kHead), Vec3(0, 0, 0.055), 0.065, -1});
  for (const char *n : {"LTibia", "RTibia"})
    s.push_back({link(n), Vec3(0.03, 0, 0), 0.025, -1}); // the knee caps
  for (const char *n : {"LForeArm", "RForeArm"})
    s.push_back({link(n), Vec3(0, 0, 0), 0.02, -1}); // elbows
  for (const char *n : {"LWrist", "RWrist"})
    s.push_back({link(n), Vec3(0.06, 0, 0), 0.025, -1}); // hands
  for (const char *n : {"LBicep", "RBicep"})
    s.push_back({link(n), Vec3(0.05, 0, 0), 0.025, -1});
  return s;
}

// The surfaces that push the ball (Simbody's sphere-sphere contact): toes and shins.
void add_ball_surfaces(Body &b, std::string_view name, ContactCliqueId clique) {
  const ContactMaterial m = field_material();
  auto sphere = [&](const Vec3 &at, double r) {
    b.addContactSurface(Transform(at),
                        ContactSurface(ContactGeometry::Sphere(r), m).joinClique(clique));
  };
  if (name == "LFoot" || name == "RFoot")
    for (double y : {-0.02, 0.02})
      sphere(Vec3(0.07, y, -0.025), 0.02);
  if (name == "LTibia" || name == "RTibia")
    sphere(Vec3(0.015, 0, -0.05), 0.03);
}

} // namespace

Servos::Servos(std::array<MobilizedBody, 25> &mobod, std::array<int, v6::kJoints> link_of,
               int coupled)
    : mobod_(mobod), link_of_(link_of), coupled_(coupled) {
  cmd_.stiffness.fill(1.0);
}

void Servos::calcForce(const State &s, Vector_<SpatialVec> &, Vector_<Vec3> &,
                       Vector &mobility_forces) const {
  auto friction = [](double u, double tmax) {
    return -kFriction * tmax * std::tanh(u / 0.05) - kViscous * u;
  };
  for (std::size_t j = 0; j < v6::kJoints; ++j) {
    if (link_of_[j] < 0)
      continue;
    const MobilizedBody &b = mobod_[std::size_t(link_of_[j])];
    const auto &spec = v6::kJointSpecs[j];
    const double q = b.getOneQ(s, MobilizerQIndex(0)), u = b.getOneU(s, MobilizerUIndex(0));
    const double st = cmd_.stiffness[j];
    double tau = friction(u, spec.max_torque);
    if (st > 0) {
      const double duty = std::clamp((cmd_.position[j] - q) / kSaturation, -st, st);
      tau += spec.max_torque * (duty - u / spec.max_speed);
    }
    b.applyOneMobilityForce(s, MobilizerUIndex(0), tau, mobility_forces);
  }
  const auto &lh = v6::kJointSpecs[v6::index(J::LHipYawPitch)];
  const MobilizedBody &l = mobod_[std::size_t(link_of_[v6::index(J::LHipYawPitch)])];
  const MobilizedBody &r = mobod_[std::size_t(coupled_)];
  const double u = r.getOneU(s, MobilizerUIndex(0));
  const double couple =
      -kCoupling * (r.getOneQ(s, MobilizerQIndex(0)) - l.getOneQ(s, MobilizerQIndex(0))) -
      kCouplingDamping * (u - l.getOneU(s, MobilizerUIndex(0)));
  r.applyOneMobilityForce(s, MobilizerUIndex(0), friction(u, lh.max_torque) + couple,
                          mobility_forces);
  l.applyOneMobilityForce(s, MobilizerUIndex(0), -couple, mobility_forces);
}

Vec3 GroundContact::force(const State &s, const Sphere &c, Vec3 &point) const {
  const MobilizedBody &b = mobod_[std::size_t(c.link)];
  const Vec3 p = b.findStationLocationInGround(s, c.centre);
  const double depth = c.radius - p[2];
  if (depth <= 0)
    return Vec3(0);
  point = Vec3(p[0], p[1], p[2] - c.radius + depth / 2);
  const Vec3 v = b.findStationVelocityInGround(s, c.centre);
  const double fn =
      std::max(0.0, kStiffness * std::pow(depth, 1.5) * (1 - 1.5 * kDissipation * v[2]));
  const Vec3 vt(v[0], v[1], 0);
  const Vec3 ft = -kFriction * fn * vt / std::sqrt(vt.normSqr() + kTransition * kTransition);
  return Vec3(ft[0], ft[1], fn);
}

void GroundContact::calcForce(const State &s, Vector_<SpatialVec> &body_forces, Vector_<Vec3> &,
                              Vector &) const {
  for (const Sphere &c : spheres_) {
    Vec3 point;
    const Vec3 f = force(s, c, point);
    if (f[2] <= 0)
      continue;
    const MobilizedBody &b = mobod_[std::size_t(c.link)];
    b.applyForceToBodyPoint(s, b.findStationAtGroundPoint(s, point), f, body_forces);
  }
}

std::array<double, 8> GroundContact::fsr(const State &s) const {
  std::array<double, 8> kg{};
  for (const Sphere &c : spheres_)
    if (c.fsr >= 0) {
      Vec3 point;
      kg[std::size_t(c.fsr)] = force(s, c, point)[2] / 9.81;
    }
  return kg;
}

double GroundContact::lowest(const State &s) const {
  double z = Infinity;
  for (const Sphere &c : spheres_)
    z = std::min(z, mobod_[std::size_t(c.link)].findStationLocationInGround(s, c.centre)[2] -
                        c.radius);
  return z;
}

bool GroundContact::touches(const State &s, int link) const {
  for (const Sphere &c : spheres_)
    if (c.link == link &&
        mobod_[std::size_t(c.link)].findStationLocationInGround(s, c.centre)[2] < c.radius)
      return true;
  return false;
}

void NaoBody::build(SimbodyMatterSubsystem &matter, GeneralForceSubsystem &forces,
                    ContactCliqueId robot_clique) {
  matter_ = &matter;
  link_of.fill(-1);
  int coupled = -1;
  for (std::size_t i = 0; i < v6::kLinks.size(); ++i) {
    const v6::Link &l = v6::kLinks[i];
    const Inertia about_com(Vec3(l.inertia[0], l.inertia[1], l.inertia[2]),
                            Vec3(l.inertia[3], l.inertia[4], l.inertia[5]));
    Inertia about_joint = about_com.shiftFromMassCenter(vec(l.com), l.mass);
    if (l.joint != J::none) {
      // The motor's rotor, geared up, as a disc on the joint's axis in the solid it drives: its
      // inertia about that axis (reduction squared) is what the joint's servo mostly moves. The
      // hips' shared motor: half on each side.
      const bool hip = l.joint == J::RHipYawPitch || l.joint == J::LHipYawPitch;
      const J m = l.joint == J::RHipYawPitch ? J::LHipYawPitch : l.joint;
      const double arm = v6::armature(v6::kJointSpecs[v6::index(m)]) / (hip ? 2 : 1);
      const Vec3 a = vec(l.axis) / vec(l.axis).norm();
      about_joint += Inertia(arm / 2 * (Mat33(1) + a * ~a));
    }
    Body::Rigid body(MassProperties(l.mass, vec(l.com), about_joint));
    add_ball_surfaces(body, l.name, robot_clique);
    if (l.parent < 0) {
      mobod[i] = MobilizedBody::Free(matter.Ground(), Transform(), body, Transform());
      continue;
    }
    // A Pin turns about its frames' z: both frames carry the joint's axis as z, so the child's
    // frame is parallel to its parent's at q = 0 (the zero posture).
    const Rotation axis(UnitVec3(vec(l.axis)), ZAxis);
    mobod[i] = MobilizedBody::Pin(mobod[std::size_t(l.parent)], Transform(axis, vec(l.offset)),
                                  body, Transform(axis, Vec3(0)));
    if (l.joint == J::RHipYawPitch) {
      coupled = int(i);
      continue;
    }
    link_of[v6::index(l.joint)] = int(i);
  }
  for (std::size_t i = 0; i < v6::kLinks.size(); ++i) {
    const v6::Link &l = v6::kLinks[i];
    if (l.parent < 0)
      continue;
    const J j = l.joint == J::RHipYawPitch ? J::LHipYawPitch : l.joint;
    const auto &spec = v6::kJointSpecs[v6::index(j)];
    // The mechanical end stops, just beyond the joint's documented range.
    const Force::MobilityLinearStop stop(forces, mobod[i], MobilizerQIndex(0), 50, 1,
                                         spec.min - 0.01, spec.max + 0.01);
  }
  // One motor, two joints: the right hip's yaw-pitch joint follows the left one's through the
  // gear train, modelled as a stiff torsional spring between them (Servos), not a constraint: a
  // constraint's projection cost a third of the speed (measured), and the spring keeps them within
  // 0.1 degree under a leg's load.
  this->coupled = std::size_t(coupled);
  servo = new Servos(mobod, link_of, coupled);
  // Handles: the force subsystem owns the forces and their implementations.
  const Force::Custom servos(forces, servo);
  ground = new GroundContact(mobod, ground_spheres());
  const Force::Custom contact(forces, ground);
}

void NaoBody::stand(State &s, const MultibodySystem &system, const nao::JointVector &posture,
                    double x, double y, double theta) {
  for (std::size_t i = 0; i < v6::kLinks.size(); ++i) {
    const J j = v6::kLinks[i].joint;
    if (j == J::none)
      continue;
    const J jj = j == J::RHipYawPitch ? J::LHipYawPitch : j;
    mobod[i].setOneQ(s, MobilizerQIndex(0), posture[v6::index(jj)]);
  }
  servo->commands().position = posture;
  hand = {posture[v6::index(J::LHand)], posture[v6::index(J::RHand)]};
  // Feet flat: the torso pitched against the leg's pitch joints.
  const double legs = posture[v6::index(J::LHipPitch)] + posture[v6::index(J::LKneePitch)] +
                      posture[v6::index(J::LAnklePitch)];
  const Rotation R = Rotation(theta, ZAxis) * Rotation(-legs, YAxis);
  auto &torso = MobilizedBody::Free::updDowncast(mobod[v6::kTorso]);
  torso.setQToFitTransform(s, Transform(R, Vec3(x, y, 0.5)));
  system.realize(s, Stage::Position);
  const double low = ground->lowest(s);
  torso.setQToFitTransform(s, Transform(R, Vec3(x, y, 0.5 - low - 0.0005)));
  system.realize(s, Stage::Position);
}

void NaoBody::hands_cycle(double dt) {
  for (std::size_t k = 0; k < 2; ++k) {
    const std::size_t j = v6::index(k == 0 ? J::LHand : J::RHand);
    const double step = v6::kJointSpecs[j].max_speed * dt;
    if (servo->commands().stiffness[j] > 0)
      hand[k] += std::clamp(servo->commands().position[j] - hand[k], -step, step);
  }
}

nao::JointVector NaoBody::positions(const State &s, bool encoder_steps) const {
  nao::JointVector q{};
  for (std::size_t j = 0; j < v6::kJoints; ++j) {
    if (link_of[j] >= 0)
      q[j] = mobod[std::size_t(link_of[j])].getOneQ(s, MobilizerQIndex(0));
    else
      q[j] = hand[j == v6::index(J::LHand) ? 0 : 1];
    if (encoder_steps)
      q[j] = std::round(q[j] / v6::kEncoderStep) * v6::kEncoderStep;
  }
  return q;
}

NaoImu NaoBody::imu(const State &s) const {
  const MobilizedBody &t = mobod[v6::kTorso];
  const Rotation &R = t.getBodyRotation(s);
  const Vec3 w = ~R * t.getBodyAngularVelocity(s);
  const Vec3 a = ~R * (t.findStationAccelerationInGround(s, vec(v6::kImu)) - Vec3(0, 0, -9.81));
  NaoImu m;
  m.gyroscope = {w[0], w[1], w[2]};
  m.accelerometer = {a[0], a[1], a[2]};
  m.angles = {std::atan2(R[2][1], R[2][2]),
              std::atan2(-R[2][0], std::sqrt(R[2][1] * R[2][1] + R[2][2] * R[2][2]))};
  return m;
}

double NaoBody::mass(const State &s) const {
  double m = 0;
  for (const MobilizedBody &b : mobod)
    m += b.getBodyMass(s);
  return m;
}

} // namespace fb::sim
