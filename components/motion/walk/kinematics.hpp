// The Nao's legs, forward and inverse: where a sole is for six joint angles, and the angles that
// put a sole where the walk wants it. Both from the one table of the robot's mechanics
// (fb/nao/nao_v6.hpp's kLinks), so the walk and the simulator agree on every offset and axis.
// Frames: the torso's (x forward, y left, z up); a sole's frame sits on the ground under its
// ankle-roll axis (kFootHeight below it), parallel to the foot.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <optional>

namespace fb::walk {

// One leg's joints, hip to ankle. hip_yaw_pitch is one motor for both legs (LHipYawPitch drives
// RHipYawPitch): a pair of legs has one value of it.
struct LegAngles {
  double hip_yaw_pitch = 0, hip_roll = 0, hip_pitch = 0, knee = 0, ankle_pitch = 0, ankle_roll = 0;
  std::array<double, 6> array() const {
    return {hip_yaw_pitch, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll};
  }
  static LegAngles of(const std::array<double, 6> &a) {
    return {a[0], a[1], a[2], a[3], a[4], a[5]};
  }
};

enum class Side { left, right };

// The sole's pose in the torso frame.
Eigen::Isometry3d sole_pose(Side side, const LegAngles &q);

// The angles that put the sole at `sole` (torso frame), within the joints' ranges, starting from
// `seed` (the last cycle's: a few Newton steps). With hip_yaw_pitch fixed (the other leg's), the
// leg has five joints for six targets: the position is met and the orientation as near as can be.
// Nothing when the pose is out of reach (the residual left is over 1 mm or 0.02 rad).
struct Reach {
  LegAngles q;
  double position_error = 0, orientation_error = 0; // m, rad
};
std::optional<Reach> solve_leg(Side side, const Eigen::Isometry3d &sole, const LegAngles &seed,
                               std::optional<double> hip_yaw_pitch = std::nullopt);

} // namespace fb::walk
