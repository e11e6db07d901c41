// The robot's I/O contract: the blackboard variables, types and units a Nao exposes, whichever
// backend (the Simbody simulator, a video file, a real robot) stands behind them. Perception and
// actuation components use these names only, so the same code runs on robot and simulator.
//
// variable            type    unit / meaning                                     written by
// Camera/image        blob    image header (width, height, stride, format,       backend
//                             capture_ns, frame) and pixels
// Camera/resolution   string  "640x480", "320x240", "160x120" (kVGA/kQVGA/kQQVGA) anyone
// Camera/colorspace   string  "BGR", "HSV" or "YUV422"                           anyone
// Camera/fps          int     frames per second, 1..30                           anyone
// Camera/active       string  "top" or "bottom" (NaoCam's camera switch)         anyone
// Camera/model        string  "v3", "v4" or "v6": the head's cameras (fields of  backend
//                             view, fb/nao/camera.hpp)
// HeadYaw/position    double  rad, + = left; limits +-2.0857                     backend
// HeadPitch/position  double  rad, + = down; limits -0.672 .. +0.515             backend
// HeadYaw/velocity    double  rad/s command, clamped to +-8.27 (changeAngles)    Head
// HeadPitch/velocity  double  rad/s command, clamped to +-7.19                   Head
// HeadYaw/target      double  rad, with HeadYaw/speed (fraction 0..1): setAngles anyone
// HeadPitch/target    double  rad, with HeadPitch/speed                          anyone
// Walk/target         vector  [vx, vy, wtheta], fractions in [-1, 1] of the      Turn,
//                             walk's maxima (setWalkTargetVelocity); 0 = stop    GoStraight
// Walk/odometry       vector  [x m, y m, theta rad] since start                  backend
// Motion/Synchro      int     ms of the robot clock (the paper's motion tick)    backend
//
// The last written of velocity and target decides a head joint's mode. Out-of-range commands are
// clamped and counted (sim/clamped).
#pragma once

#include <array>
#include <string_view>

namespace fb::nao {

inline constexpr std::string_view kCameraImage = "Camera/image";
inline constexpr std::string_view kCameraResolution = "Camera/resolution";
inline constexpr std::string_view kCameraColorspace = "Camera/colorspace";
inline constexpr std::string_view kCameraFps = "Camera/fps";
inline constexpr std::string_view kCameraActive = "Camera/active";
// string, "v3", "v4" or "v6": which Nao head's cameras (their fields of view, fb/nao/camera.hpp)
// the backend has. Written by the backend; behaviours take their geometry from it.
inline constexpr std::string_view kCameraModel = "Camera/model";
inline constexpr std::string_view kHeadYawPosition = "HeadYaw/position";
inline constexpr std::string_view kHeadPitchPosition = "HeadPitch/position";
inline constexpr std::string_view kHeadYawVelocity = "HeadYaw/velocity";
inline constexpr std::string_view kHeadPitchVelocity = "HeadPitch/velocity";
inline constexpr std::string_view kHeadYawTarget = "HeadYaw/target";
inline constexpr std::string_view kHeadPitchTarget = "HeadPitch/target";
inline constexpr std::string_view kHeadYawSpeed = "HeadYaw/speed";
inline constexpr std::string_view kHeadPitchSpeed = "HeadPitch/speed";
inline constexpr std::string_view kWalkTarget = "Walk/target";
inline constexpr std::string_view kWalkOdometry = "Walk/odometry";
inline constexpr std::string_view kMotionSynchro = "Motion/Synchro";

// Joint limits and speeds (Aldebaran documentation; URDF velocity limits).
inline constexpr double kHeadYawMin = -2.0857, kHeadYawMax = 2.0857, kHeadYawMaxSpeed = 8.27;
inline constexpr double kHeadPitchMin = -0.672, kHeadPitchMax = 0.515, kHeadPitchMaxSpeed = 7.19;
// The head joints' height over the ground when the Nao stands (the planar model's fixed neck; the
// behaviours' camera geometry).
inline constexpr double kNeckHeight = 0.43;

// The first part of every name a robot's backend owns: the variables above, the joints'
// (joints.hpp), its ground truth (sim/ in the simulator) and its actuators (actuators.hpp). A
// second robot has all of them under its namespace (fb-sim --robot nao2=FILE: nao2/HeadYaw/...),
// and its tree runs with ROOT = "nao2/ROOT" for each (launch/followball_second_robot.toml).
inline constexpr std::array<std::string_view, 14> kRobotRoots = {
    "Camera", "HeadYaw", "HeadPitch", "Walk", "Motion", "Joints",  "IMU",
    "FSR",    "sim",     "legs",      "head", "body",   "Battery", "LoLA"};

} // namespace fb::nao
