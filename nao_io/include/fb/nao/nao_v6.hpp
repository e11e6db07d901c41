// The Nao V6's mechanical facts, in one place: its 25 joints in LoLA's order (names, ranges,
// speeds, torques), its 25 solids (mass, centre of mass, inertia, where each joint sits on its
// parent) and where its sensors are. The simulator builds its articulated Nao from these tables; a
// walking engine and the LoLA backend take their joint order, ranges and link lengths from here
// too.
//
// Sources (every number below comes from one of them; nothing is fitted):
// - Aldebaran's NAO documentation, "Joints", "Links", "Masses" (H25 V5/V6: the V6 kept the V5's
//   mechanics) and "Motors" pages (http://doc.aldebaran.com/2-8/family/nao_technical/).
// - The robot description published with the NAOqi ROS packages (ros-naoqi/nao_robot,
//   nao_description/urdf/naoV50_generated_urdf/nao.urdf), generated from Aldebaran's model: the
//   masses, centres of mass and inertias below are its values (inertia about the centre of mass,
//   axes of the zero posture), its joint limits ("lower"/"upper"), maximum speeds ("velocity") and
//   torques ("effort"), its FSR, IMU and camera frames. They sum to 5.305 kg, Aldebaran's "whole
//   robot" mass for the H25 V5.
// - LoLA's joint and FSR order: the RoboCup teams' open backends (ros-sports/nao_lola
//   lola_enums.hpp; B-Human's and the HULKs' agree).
// Frames: x forward, y left, z up; in the zero posture (legs straight, arms forward) every solid's
// frame is parallel to the torso's, so each joint is an offset and an axis in its parent's frame.
#pragma once

#include <array>
#include <cstddef>
#include <string_view>

namespace fb::nao::v6 {

// The 25 joints a Nao reports, in LoLA's order (LoLA's "Position", "Stiffness", "Current" arrays).
// RHipYawPitch is not among them: one motor drives both hips' yaw-pitch joints, and the right one
// always equals LHipYawPitch; it appears only as the mechanical joint of the right pelvis.
enum class J : int {
  none = -1,
  HeadYaw,
  HeadPitch,
  LShoulderPitch,
  LShoulderRoll,
  LElbowYaw,
  LElbowRoll,
  LWristYaw,
  LHipYawPitch,
  LHipRoll,
  LHipPitch,
  LKneePitch,
  LAnklePitch,
  LAnkleRoll,
  RHipRoll,
  RHipPitch,
  RKneePitch,
  RAnklePitch,
  RAnkleRoll,
  RShoulderPitch,
  RShoulderRoll,
  RElbowYaw,
  RElbowRoll,
  RWristYaw,
  LHand,
  RHand,
  RHipYawPitch // mechanical only: coupled to LHipYawPitch
};
inline constexpr std::size_t kJoints = 25;
constexpr std::size_t index(J j) {
  return std::size_t(j);
}

struct JointSpec {
  std::string_view name;
  double min, max;   // rad (the hands: 0 closed .. 1 open)
  double max_speed;  // rad/s: the motor's no-load speed through its gear
  double max_torque; // N m (URDF "effort")
  double reduction;  // the gear's ratio ("Motors" page; URDF transmissions)
  int motor;         // the motor's type: 1 the legs' (22 mm), 2 the arms' and head's (17 mm)
};

// A motor's rotor inertia (kg m^2), seen at its joint multiplied by the reduction squared (the
// "armature"; it dominates the light arm solids' own inertia). Aldebaran does not publish it:
// these are estimates for coreless DC motors of those diameters, and they are the model's.
inline constexpr double kRotorInertia[3] = {0, 1.0e-7, 0.3e-7};
constexpr double armature(const JointSpec &j) {
  return kRotorInertia[j.motor] * j.reduction * j.reduction;
}

// clang-format off
inline constexpr std::array<JointSpec, kJoints> kJointSpecs{{
    {"HeadYaw", -2.08567, 2.08567, 8.26797, 1.547, 150.27, 2},
    {"HeadPitch", -0.671952, 0.514872, 7.19407, 1.532, 173.22, 2},
    {"LShoulderPitch", -2.08567, 2.08567, 8.26797, 1.329, 150.27, 2},
    {"LShoulderRoll", -0.314159, 1.32645, 7.19407, 1.7835, 173.22, 2},
    {"LElbowYaw", -2.08567, 2.08567, 8.26797, 1.547, 150.27, 2},
    {"LElbowRoll", -1.54462, -0.0349066, 7.19407, 1.532, 173.22, 2},
    {"LWristYaw", -1.82387, 1.82387, 24.6229, 0.4075, 50.61, 2},
    {"LHipYawPitch", -1.14529, 0.740718, 4.16174, 3.348, 201.3, 1},
    {"LHipRoll", -0.379435, 0.79046, 4.16174, 3.348, 201.3, 1},
    {"LHipPitch", -1.53589, 0.48398, 6.40239, 3.023, 130.85, 1},
    {"LKneePitch", -0.0923279, 2.11255, 6.40239, 3.023, 130.85, 1},
    {"LAnklePitch", -1.18944, 0.922581, 6.40239, 3.023, 130.85, 1},
    {"LAnkleRoll", -0.397761, 0.768992, 4.16174, 3.348, 201.3, 1},
    {"RHipRoll", -0.79046, 0.379435, 4.16174, 3.348, 201.3, 1},
    {"RHipPitch", -1.53589, 0.48398, 6.40239, 3.0226, 130.85, 1},
    {"RKneePitch", -0.0923279, 2.11255, 6.40239, 3.0226, 130.85, 1},
    {"RAnklePitch", -1.1863, 0.932006, 6.40239, 3.0226, 130.85, 1},
    {"RAnkleRoll", -0.768992, 0.397761, 4.16174, 3.348, 201.3, 1},
    {"RShoulderPitch", -2.08567, 2.08567, 8.26797, 1.329, 150.27, 2},
    {"RShoulderRoll", -1.32645, 0.314159, 7.19407, 1.783, 173.22, 2},
    {"RElbowYaw", -2.08567, 2.08567, 8.26797, 1.547, 150.27, 2},
    {"RElbowRoll", 0.0349066, 1.54462, 7.19407, 1.532, 173.22, 2},
    {"RWristYaw", -1.82387, 1.82387, 24.6229, 0.4075, 50.61, 2},
    {"LHand", 0.0, 1.0, 8.33, 0.292, 36.24, 2},
    {"RHand", 0.0, 1.0, 8.33, 0.292, 36.24, 2},
}};
// clang-format on

// A solid: the joint that moves it (J::none: the torso, free), where that joint sits in the
// parent's frame and its axis there; mass (kg), centre of mass (m, own frame) and inertia about
// the centre of mass {Ixx, Iyy, Izz, Ixy, Ixz, Iyz} (kg m^2). The hands' fingers are not solids
// of their own: their mass is in the wrist's.
struct Link {
  std::string_view name;
  int parent; // index into kLinks; -1 for the torso
  J joint;
  std::array<double, 3> offset, axis;
  double mass;
  std::array<double, 3> com;
  std::array<double, 6> inertia;
};

// clang-format off
inline constexpr std::array<Link, 25> kLinks{{
    {"Torso", -1, J::none, {0, 0, 0}, {0, 0, 0}, 1.04956, {-0.00413, 0, 0.04342}, {0.00308361, 0.0028835, 0.0015924, 1.43116e-05, -3.30211e-05, -2.70793e-05}},
    {"Neck", 0, J::HeadYaw, {0, 0, 0.1265}, {0, 0, 1}, 0.07842, {-1e-05, 0, -0.02742}, {1.60324e-05, 1.70394e-05, 5.53372e-06, 1.57e-09, 3.16276e-09, -5.295e-08}},
    {"Head", 1, J::HeadPitch, {0, 0, 0}, {0, 1, 0}, 0.60533, {-0.00112, 0, 0.05258}, {0.000957766, 0.000816836, 0.000984976, 8.78814e-06, 5.33702e-06, -2.99579e-05}},
    {"LShoulder", 0, J::LShoulderPitch, {0, 0.098, 0.1}, {0, 1, 0}, 0.09304, {-0.00165, -0.02663, 0.00014}, {1.83025e-05, 1.39005e-05, 2.01862e-05, 2.06011e-06, 1.88776e-09, -3.66592e-07}},
    {"LBicep", 3, J::LShoulderRoll, {0, 0, 0}, {0, 0, 1}, 0.15777, {0.02455, 0.00563, 0.0033}, {8.7181e-05, 0.000274712, 0.000241812, -2.53381e-05, -1.4213e-05, 4.71439e-07}},
    {"LElbow", 4, J::LElbowYaw, {0.105, 0.015, 0}, {1, 0, 0}, 0.06483, {-0.02744, 0, -0.00014}, {5.59588e-06, 2.66179e-05, 2.76294e-05, 4.21e-09, 2.92241e-07, -1.84e-09}},
    {"LForeArm", 5, J::LElbowRoll, {0, 0, 0}, {0, 0, 1}, 0.07761, {0.02556, 0.00281, 0.00076}, {2.46746e-05, 3.83837e-05, 3.59708e-05, 3.23152e-06, 1.58221e-06, 1.39194e-07}},
    {"LWrist", 6, J::LWristYaw, {0.05595, 0, 0}, {1, 0, 0}, 0.18533, {0.03434, -0.00088, 0.00308}, {6.86477e-05, 0.000135756, 0.000133228, 1.15465e-07, -2.87254e-06, 2.67539e-06}},
    {"RShoulder", 0, J::RShoulderPitch, {0, -0.098, 0.1}, {0, 1, 0}, 0.09304, {-0.00165, 0.02663, 0.00014}, {1.83025e-05, 1.39005e-05, 2.01862e-05, -2.06011e-06, 1.88776e-09, 3.66592e-07}},
    {"RBicep", 8, J::RShoulderRoll, {0, 0, 0}, {0, 0, 1}, 0.15777, {0.02455, -0.00563, 0.0033}, {0.000103401, 0.00027077, 0.000254529, 5.48849e-05, -1.32643e-05, 9.16707e-06}},
    {"RElbow", 9, J::RElbowYaw, {0.105, -0.015, 0}, {1, 0, 0}, 0.06483, {-0.02744, 0, -0.00014}, {5.59588e-06, 2.66179e-05, 2.76294e-05, 4.21e-09, 2.92241e-07, -1.84e-09}},
    {"RForeArm", 10, J::RElbowRoll, {0, 0, 0}, {0, 0, 1}, 0.07761, {0.02556, -0.00281, 0.00076}, {2.47331e-05, 3.84719e-05, 3.59319e-05, -3.2418e-06, 9.06451e-07, -1.38804e-07}},
    {"RWrist", 11, J::RWristYaw, {0.05595, 0, 0}, {1, 0, 0}, 0.18533, {0.03434, 0.00088, 0.00308}, {6.86477e-05, 0.000135756, 0.000133228, 1.13165e-05, -2.87254e-06, 3.68003e-06}},
    {"LPelvis", 0, J::LHipYawPitch, {0, 0.05, -0.085}, {0, 0.707106, -0.707106}, 0.06981, {-0.00781, -0.01114, 0.02661}, {2.3407e-05, 4.76355e-05, 4.97021e-05, 1.07922e-06, -1.76003e-06, 2.76058e-06}},
    {"LHip", 13, J::LHipRoll, {0, 0, 0}, {1, 0, 0}, 0.14053, {-0.01549, 0.00029, -0.00515}, {2.38445e-05, 6.08246e-05, 5.43691e-05, -6.53605e-07, 7.12893e-06, -2.14072e-07}},
    {"LThigh", 14, J::LHipPitch, {0, 0, 0}, {0, 1, 0}, 0.38968, {0.00138, 0.00221, -0.05373}, {0.000509844, 0.000465358, 0.000301098, 2.11296e-06, 5.64129e-05, -7.91029e-06}},
    {"LTibia", 15, J::LKneePitch, {0, 0, -0.1}, {0, 1, 0}, 0.30142, {0.00453, 0.00225, -0.04936}, {0.000446171, 0.000388084, 0.000185516, 3.70584e-06, -3.09008e-05, 6.01953e-06}},
    {"LAnkle", 16, J::LAnklePitch, {0, 0, -0.1029}, {0, 1, 0}, 0.13416, {0.00045, 0.00029, 0.00685}, {3.22034e-05, 6.7943e-05, 5.48269e-05, -8.83212e-09, 4.27549e-06, 2.84849e-07}},
    {"LFoot", 17, J::LAnkleRoll, {0, 0, 0}, {1, 0, 0}, 0.17184, {0.02542, 0.0033, -0.03239}, {8.72911e-05, 0.000353024, 0.000412846, 8.71925e-06, -2.10563e-06, 3.73459e-07}},
    {"RPelvis", 0, J::RHipYawPitch, {0, -0.05, -0.085}, {0, 0.707106, 0.707106}, 0.06981, {-0.00781, 0.01114, 0.02661}, {3.18766e-05, 5.18361e-05, 5.39657e-05, -1.07152e-06, -1.77295e-06, -7.00664e-06}},
    {"RHip", 19, J::RHipRoll, {0, 0, 0}, {1, 0, 0}, 0.14053, {-0.01549, -0.00029, -0.00515}, {2.38475e-05, 6.0824e-05, 5.43727e-05, 6.12085e-07, 7.10235e-06, 2.12392e-07}},
    {"RThigh", 20, J::RHipPitch, {0, 0, 0}, {0, 1, 0}, 0.38968, {0.00138, -0.00221, -0.05373}, {0.000510607, 0.0004665, 0.000301333, -2.02799e-06, 5.69893e-05, 7.09563e-06}},
    {"RTibia", 21, J::RKneePitch, {0, 0, -0.1}, {0, 1, 0}, 0.30142, {0.00453, -0.00225, -0.04936}, {0.000446921, 0.000387711, 0.000183741, -3.96872e-06, -3.94009e-05, -5.00034e-06}},
    {"RAnkle", 22, J::RAnklePitch, {0, 0, -0.1029}, {0, 1, 0}, 0.13416, {0.00045, -0.00029, 0.00685}, {3.22017e-05, 6.79885e-05, 5.48747e-05, 4.68321e-08, 4.28821e-06, -2.71089e-07}},
    {"RFoot", 23, J::RAnkleRoll, {0, 0, 0}, {1, 0, 0}, 0.17184, {0.02542, -0.0033, -0.03239}, {8.71513e-05, 0.000352156, 0.000412125, -8.53992e-06, -2.35184e-06, -4.81708e-07}},
}};
// clang-format on
inline constexpr std::size_t kTorso = 0, kHead = 2, kLFoot = 18, kRFoot = 24;
inline constexpr double kDocumentedMass = 5.30535; // kg: "Masses", whole robot (H25 V5)

// The sole is 45.11 mm below the ankle-roll axis (URDF l_sole, Aldebaran's FootHeight).
inline constexpr double kFootHeight = 0.04511;
// The four force-sensitive resistors under each foot, in the foot's frame (m), in LoLA's FSR
// order: front left, front right, rear left, rear right (LoLA reports kg).
inline constexpr std::array<std::array<double, 2>, 4> kLeftFsr{
    {{0.07025, 0.0299}, {0.07025, -0.0231}, {-0.03025, 0.0299}, {-0.02965, -0.0191}}};
inline constexpr std::array<std::array<double, 2>, 4> kRightFsr{
    {{0.07025, 0.0231}, {0.07025, -0.0299}, {-0.03025, 0.0191}, {-0.02965, -0.0299}}};
// The inertial unit, in the torso's frame (URDF ImuTorsoAccelerometer_frame).
inline constexpr std::array<double, 3> kImu{-0.008, 0.00606, 0.027};
// Joint encoders: 12-bit magnetic rotary encoders, 4096 steps a turn.
inline constexpr double kEncoderStep = 2 * 3.14159265358979323846 / 4096;

} // namespace fb::nao::v6
