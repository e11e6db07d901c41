// The robot's joint-level I/O contract: what a Nao's body reads and takes every LoLA cycle, the
// same variables whichever backend fills them (fb-sim --model nao today, a LoLA backend on a V6).
// A walking engine or a posture player writes the commands; the backend executes them at its
// cycle and publishes the sensors at the same rate. Each quantity is one vector in LoLA's order
// (fb/nao/nao_v6.hpp: HeadYaw, HeadPitch, LShoulderPitch, ... LHand, RHand), so one cycle's
// commands and readings are each written at once, never half old and half new.
//
// variable              type    unit / meaning                                      written by
// Joints/position       vector  25 rad, measured (the encoders' resolution)          backend
// Joints/<name>         double  the same, one joint by name (Joints/LKneePitch), for  backend
//                               tools: fbctl watch, plots; engines read the vector
// Joints/current        vector  25 A; 0 from the simulator (currents are not modelled) backend
// Joints/temperature    vector  25 deg C, each motor's (LoLA's "Temperature")         backend
// Joints/command        vector  25 rad: where each joint's servo should go           motion
// Joints/stiffness      vector  25 in [0, 1]: the fraction of each motor's maximum   motion
//                               torque its servo may use; 0 lets the joint go limp
// IMU/gyroscope         vector  3 rad/s about the torso's x, y, z                    backend
// IMU/accelerometer     vector  3 m/s^2 in the torso's frame (+9.81 on z at rest)    backend
// IMU/angles            vector  2 rad: the torso's roll (x) and pitch (y) to gravity backend
// FSR/left, FSR/right   vector  4 kg each: front left, front right, rear left, rear backend
//                               right (LoLA's FSR order)
// Joints/cycle          int     cycles since start, one every kCycle (83 Hz)          backend
// Battery/charge        double  0..1 (LoLA's Battery[0]; the simulator's is full)     backend
//
// The head is also the Head's: a HeadYaw/HeadPitch velocity or target (fb/nao/io.hpp) younger
// than the backend's command timeout moves the head joints; otherwise Joints/command's first two
// entries do. Commands older than that timeout (or never written) count as the safe posture
// below at full stiffness: a Nao whose motion has stopped stands still rather than falling (a limp
// Nao falls). The "body" actuator (fb/nao/actuators.hpp) guards them like the head and walk
// commands. A vector of another length, or a NaN in it, is refused and counted (sim/clamped).
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "fb/nao/nao_v6.hpp"

namespace fb::nao {

inline constexpr std::string_view kJointPosition = "Joints/position";
inline constexpr std::string_view kJointCurrent = "Joints/current";
inline constexpr std::string_view kJointCommand = "Joints/command";
inline constexpr std::string_view kJointStiffness = "Joints/stiffness";
inline constexpr std::string_view kImuGyroscope = "IMU/gyroscope";
inline constexpr std::string_view kImuAccelerometer = "IMU/accelerometer";
inline constexpr std::string_view kImuAngles = "IMU/angles";
inline constexpr std::string_view kFsrLeft = "FSR/left";
inline constexpr std::string_view kFsrRight = "FSR/right";
inline constexpr std::string_view kJointCycle = "Joints/cycle";
inline constexpr std::string_view kJointTemperature = "Joints/temperature";
inline constexpr std::string_view kBatteryCharge = "Battery/charge";
// The walk's state the behaviour sees: true from a fall on (soft, protective, walks no more).
inline constexpr std::string_view kMotionFallen = "Motion/fallen";

// LoLA's cycle: one sensor packet and one command packet every 12 ms.
inline constexpr double kCycle = 0.012;

using JointVector = std::array<double, v6::kJoints>;

// The standing posture (NAOqi's StandInit, rounded: knees bent, torso a little forward, arms
// down at the sides). Backends start in it and hold it when the commands go stale.
inline constexpr JointVector kStandPosture{
    0.0,  0.0,                             // head
    1.40, 0.25,  -1.20, -0.50, 0.0,        // left arm
    0.0,  0.0,   -0.45, 0.70,  -0.35, 0.0, // left leg (LHipYawPitch .. LAnkleRoll)
    0.0,  -0.45, 0.70,  -0.35, 0.0,        // right leg (RHipRoll .. RAnkleRoll)
    1.40, -0.25, 1.20,  0.50,  0.0,        // right arm
    0.0,  0.0};                            // hands closed

// "Joints/LKneePitch": joint j's position, by name.
inline std::string joint_variable(std::size_t j) {
  return "Joints/" + std::string(v6::kJointSpecs[j].name);
}

} // namespace fb::nao
