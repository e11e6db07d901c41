// The articulated Nao's parts in Simbody (nao_world.cpp puts them together): the solids on their
// joints, the servos, and the compliant contact of the body with the ground (which gives the FSRs
// their readings). Includes Simbody: only for this folder's C++17 -UNDEBUG translation units.
#pragma once

#include <Simbody.h>

#include <array>
#include <vector>

#include "fb/nao/joints.hpp"
#include "nao_world.hpp"

namespace fb::sim {

struct ServoCommands {
  nao::JointVector position{}, stiffness{};
};

// A Nao joint's servo: the motor board's position loop drives the motor's duty cycle, limited to
// the stiffness (LoLA's meaning: the fraction of the motor's torque it may use); the DC motor's
// torque falls with speed to nothing at its no-load speed (so no joint outruns its limit), and
// an unpowered motor (stiffness 0) gives no torque at all. Every joint also has friction.
class Servos : public SimTK::Force::Custom::Implementation {
public:
  // link_of[j]: the mobilized body joint j moves (-1: none, the hands); coupled: the right
  // pelvis, whose joint follows LHipYawPitch through a constraint (friction only).
  Servos(std::array<SimTK::MobilizedBody, 25> &mobod, std::array<int, nao::v6::kJoints> link_of,
         int coupled);
  void calcForce(const SimTK::State &s, SimTK::Vector_<SimTK::SpatialVec> &,
                 SimTK::Vector_<SimTK::Vec3> &, SimTK::Vector &mobility_forces) const override;
  SimTK::Real calcPotentialEnergy(const SimTK::State &) const override { return 0; }
  ServoCommands &commands() { return cmd_; }
  const ServoCommands &commands() const { return cmd_; }

  // The servo's gain, the same for every joint in units of its own torque: full torque at
  // kSaturation rad of error. Its damping is the motor's own (the torque-speed line) moving the
  // geared-up rotor (nao_v6.hpp armature()): no derivative term is needed, none is added.
  static constexpr double kSaturation = 0.05;
  static constexpr double kFriction = 0.01; // Coulomb friction, fraction of the max torque
  static constexpr double kViscous = 0.002; // N m s/rad
  // The hips' shared gear train: N m/rad and N m s/rad between LHipYawPitch and the right one.
  static constexpr double kCoupling = 300, kCouplingDamping = 0.3;

private:
  std::array<SimTK::MobilizedBody, 25> &mobod_;
  std::array<int, nao::v6::kJoints> link_of_;
  int coupled_;
  ServoCommands cmd_;
};

// Spheres on the body against the ground plane: Hunt-Crossley normal force and regularised
// Coulomb friction, as Simbody's compliant contact has them, but computed here for a fixed list
// of spheres (no broad phase) so the soles' corners are the FSRs.
class GroundContact : public SimTK::Force::Custom::Implementation {
public:
  struct Sphere {
    int link;
    SimTK::Vec3 centre; // in the link's frame
    double radius;
    int fsr; // 0..7 in LoLA's FSR order, -1: none
  };
  GroundContact(std::array<SimTK::MobilizedBody, 25> &mobod, std::vector<Sphere> spheres)
      : mobod_(mobod), spheres_(std::move(spheres)) {}
  void calcForce(const SimTK::State &s, SimTK::Vector_<SimTK::SpatialVec> &body_forces,
                 SimTK::Vector_<SimTK::Vec3> &, SimTK::Vector &) const override;
  SimTK::Real calcPotentialEnergy(const SimTK::State &) const override { return 0; }
  std::array<double, 8> fsr(const SimTK::State &s) const; // kg
  double lowest(const SimTK::State &s) const; // the lowest sphere's bottom, m (Position stage)
  bool touches(const SimTK::State &s, int link) const; // a sphere of that link is in the ground

  static constexpr double kStiffness = 2e5; // N / m^1.5: ~1 mm under a standing robot's corner
  static constexpr double kDissipation = 1; // s/m
  static constexpr double kFriction = 0.8;  // the carpet's (the field material's static value)
  // m/s: slip below it is regularised stiction. A foot under half its friction limit creeps at
  // 0.6 of it (3 cm/s); 0.02 would creep at 1.2 cm/s but halve the speed (README, the model).
  static constexpr double kTransition = 0.05;

private:
  SimTK::Vec3 force(const SimTK::State &s, const Sphere &c, SimTK::Vec3 &point) const;
  std::array<SimTK::MobilizedBody, 25> &mobod_;
  std::vector<Sphere> spheres_;
};

struct NaoBody {
  std::array<SimTK::MobilizedBody, 25> mobod; // one per nao::v6::kLinks entry
  std::array<int, nao::v6::kJoints> link_of{};
  std::size_t coupled = 0;          // the right pelvis (RHipYawPitch)
  Servos *servo = nullptr;          // owned by the force subsystem
  GroundContact *ground = nullptr;  // owned by the force subsystem
  std::array<double, 2> hand{0, 0}; // the hands are not solids: their opening moves kinematically

  void build(SimTK::SimbodyMatterSubsystem &matter, SimTK::GeneralForceSubsystem &forces,
             SimTK::ContactCliqueId robot_clique);
  // The posture, feet flat on the ground, the torso over (x, y) heading theta.
  void stand(SimTK::State &s, const SimTK::MultibodySystem &system, const nao::JointVector &posture,
             double x, double y, double theta);
  void hands_cycle(double dt);
  nao::JointVector positions(const SimTK::State &s, bool encoder_steps) const;
  NaoImu imu(const SimTK::State &s) const; // Acceleration stage
  double mass(const SimTK::State &s) const;

private:
  const SimTK::SimbodyMatterSubsystem *matter_ = nullptr;
};

} // namespace fb::sim
