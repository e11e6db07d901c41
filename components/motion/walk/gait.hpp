// The walk's step generator, as a pure function of time and command (tested without processes):
// Walk/target [vx, vy, wtheta] (fractions of the maxima, ALMotion's setWalkTargetVelocity) becomes,
// every joint cycle, where each sole should be in the torso frame. One foot swings while the other
// carries the body; the torso sways over the supporting foot; a step's size is the velocity times
// the step's period, its change from one step to the next limited. A zero target ends the step
// under way and stands, both feet down, in the standing posture (fb/nao/joints.hpp's).
#pragma once

#include <Eigen/Geometry>
#include <array>

#include "kinematics.hpp"

namespace fb::walk {

struct GaitParams {
  double period = 0.35; // s, one step
  double lift = 0.03;   // m, the swinging sole's highest (1.8 cm dragged it: half the speed)
  double sway = 0.022;  // m, the torso over the supporting foot
  double max_vx = 0.18, max_vy = 0.06; // m/s at a target of 1 (measured in fb-sim: 0.177, 0.058)
  double max_w = 1.0;                  // rad/s at a target of 1
  double max_dv = 0.05, max_dw = 0.6;  // change of a step's speed from the last, m/s, rad/s
  double lean = 0.0;                   // m: the torso ahead of the feet's middle
  // The steps' lengths over what the speed asks (v T): the soles slip and the servos lag, so the
  // body makes less than its legs are asked; measured in fb-sim against ground truth.
  double stride_forward = 1.4, stride_backward = 1.0, stride_side = 1.15, stride_turn = 1.2;
};

// The soles' poses in the torso frame, and which foot carries the body (none: both, standing).
struct Stance {
  Eigen::Isometry3d left, right;
  enum class Support { both, left, right } support = Support::both;
  double phase = 0; // 0..1 through the step
};

class Gait {
public:
  explicit Gait(GaitParams p = {});
  // dt s later, with the target [vx, vy, wtheta] in [-1, 1] each (clamped).
  Stance step(double dt, const std::array<double, 3> &target);
  bool standing() const { return standing_; }
  long steps() const { return steps_; } // steps completed since construction
  const GaitParams &params() const { return p_; }
  // Where a sole stands in the standing posture (the torso frame): the height the walk keeps.
  static Eigen::Isometry3d stand_sole(Side s);

private:
  struct Foot {
    double x = 0, y = 0, yaw = 0; // on the ground, relative to the standing position
  };
  Stance pose() const;
  void start_step(const std::array<double, 3> &speed);
  void turn(double dt, double cmd);

  GaitParams p_;
  bool standing_ = true;
  long steps_ = 0;
  Stance::Support support_ = Stance::Support::both;
  double phase_ = 0;
  std::array<double, 3> speed_{}; // of the step under way, m/s and rad/s
  double yaw_ = 0;                // the supporting foot's (the swinging one's is -yaw_)
  Foot swing_from_, swing_to_, support_from_, support_to_;
  Foot left_, right_; // now
};

} // namespace fb::walk
