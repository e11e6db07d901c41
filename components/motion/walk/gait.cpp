#include "gait.hpp"

#include <algorithm>
#include <cmath>

#include "fb/nao/joints.hpp"
#include "fb/nao/nao_v6.hpp"

namespace fb::walk {

namespace {

// The standing posture's leg angles (fb/nao/joints.hpp), hip to ankle.
LegAngles stand_angles(Side s) {
  using J = nao::v6::J;
  const auto &p = nao::kStandPosture;
  auto at = [&](J j) { return p[nao::v6::index(j)]; };
  if (s == Side::left)
    return {at(J::LHipYawPitch), at(J::LHipRoll),    at(J::LHipPitch),
            at(J::LKneePitch),   at(J::LAnklePitch), at(J::LAnkleRoll)};
  return {at(J::LHipYawPitch), at(J::RHipRoll),    at(J::RHipPitch),
          at(J::RKneePitch),   at(J::RAnklePitch), at(J::RAnkleRoll)};
}

double smooth(double phase) { // 0 -> 1 with zero speed at both ends
  return (1 - std::cos(M_PI * phase)) / 2;
}

} // namespace

Gait::Gait(GaitParams p) : p_(p) {}

Eigen::Isometry3d Gait::stand_sole(Side s) {
  static const Eigen::Isometry3d left = sole_pose(Side::left, stand_angles(Side::left)),
                                 right = sole_pose(Side::right, stand_angles(Side::right));
  return s == Side::left ? left : right; // computed once: every cycle places both soles from it
}

namespace {
// One axis's speed towards its command by at most lim; slowing down (towards zero, not past it)
// four times as fast: a stop ends within a step, near where the behaviour asked.
void approach(double &speed, double cmd, double lim) {
  const bool slower = std::abs(cmd) < std::abs(speed) && cmd * speed >= 0;
  const double l = slower ? 4 * lim : lim;
  speed += std::clamp(cmd - speed, -l, l);
}
} // namespace

void Gait::start_step(const std::array<double, 3> &cmd) {
  for (int i = 0; i < 2; ++i) // the turn changes every cycle (step())
    approach(speed_[i], cmd[i], p_.max_dv);
  const bool left_swings = support_ == Stance::Support::right;
  Foot &swing = left_swings ? left_ : right_, &support = left_swings ? right_ : left_;
  const double T = p_.period,
               dx = speed_[0] * T * (speed_[0] > 0 ? p_.stride_forward : p_.stride_backward);
  // Sideways, only the foot on the side of the motion steps out (the feet never cross): the
  // torso moves 2 vy T in those steps and nothing in the others.
  const bool outward = (speed_[1] > 0) == left_swings && speed_[1] != 0;
  const double dy = outward ? 2 * speed_[1] * T * p_.stride_side : 0;
  swing_from_ = swing, support_from_ = support;
  // Ahead, the feet end each step symmetric about the torso (a first step from standing is a
  // half step, and so is the last).
  support_to_ = {-dx / 2, support.y - dy, 0};
  swing_to_ = {dx / 2, 0, 0};
}

// Turning, the feet's yaws are opposite at every instant (the one motor of both hips' yaw-pitch
// joints can only make them so), and the supporting foot's heads for -w T / 2 by the step's end,
// from where it is, at the turn asked now: a new turn takes effect within the cycle, not at the
// next step (the commander's loop, Turn's, would oscillate on a step's delay), and each step
// still ends symmetric, so no offset is carried from step to step.
void Gait::turn(double dt, double cmd) {
  approach(speed_[2], cmd, p_.max_dw * dt / p_.period);
  const double end = -speed_[2] * p_.period * p_.stride_turn / 2,
               left_s = std::max(dt, (1 - phase_) * p_.period);
  yaw_ += (end - yaw_) * std::min(1.0, dt / left_s);
}

Stance Gait::step(double dt, const std::array<double, 3> &target) {
  std::array<double, 3> cmd{};
  const double max[3] = {p_.max_vx, p_.max_vy, p_.max_w};
  // A mix asks at most what one axis may alone: the fractions' vector is cut to length 1 (the
  // step's ellipsoid, as B-Human and rUNSWift bound it), so full ahead, aside and turning at once
  // is a step the legs can make.
  double f[3], norm = 0;
  for (int i = 0; i < 3; ++i)
    f[i] = std::clamp(std::isfinite(target[i]) ? target[i] : 0.0, -1.0, 1.0), norm += f[i] * f[i];
  norm = std::max(1.0, std::sqrt(norm));
  for (int i = 0; i < 3; ++i)
    cmd[i] = f[i] / norm * max[i];
  const bool still = cmd[0] == 0 && cmd[1] == 0 && cmd[2] == 0;
  if (standing_) {
    if (still)
      return pose();
    standing_ = false;
    // The first swing: the foot on the side of a sideways step, else the left.
    support_ = cmd[1] < 0 ? Stance::Support::left : Stance::Support::right;
    phase_ = 0;
    start_step(cmd);
  }
  phase_ += dt / p_.period;
  turn(dt, cmd[2]);
  if (phase_ >= 1) {
    ++steps_;
    (support_ == Stance::Support::right ? left_ : right_) = swing_to_;
    (support_ == Stance::Support::right ? right_ : left_) = support_to_;
    auto aligned = [](const Foot &f) { return std::abs(f.x) < 1e-4 && std::abs(f.y) < 1e-4; };
    if (still && aligned(left_) && aligned(right_) && std::abs(yaw_) < 1e-4) {
      standing_ = true, support_ = Stance::Support::both, phase_ = 0, speed_ = {}, yaw_ = 0;
      left_ = right_ = {};
      return pose();
    }
    phase_ = std::min(phase_ - 1, 0.99);
    support_ = support_ == Stance::Support::right ? Stance::Support::left : Stance::Support::right;
    yaw_ = -yaw_; // the swinging foot's yaw: it carries the body now
    start_step(cmd);
  }
  const double s = smooth(phase_);
  auto lerp = [](const Foot &a, const Foot &b, double k) {
    return Foot{a.x + (b.x - a.x) * k, a.y + (b.y - a.y) * k, a.yaw + (b.yaw - a.yaw) * k};
  };
  Foot &swing = support_ == Stance::Support::right ? left_ : right_;
  Foot &support = support_ == Stance::Support::right ? right_ : left_;
  swing = lerp(swing_from_, swing_to_, s);
  support = lerp(support_from_, support_to_, phase_); // under a torso moving at a steady speed
  support.yaw = yaw_, swing.yaw = -yaw_;
  return pose();
}

Stance Gait::pose() const {
  Stance st;
  st.support = support_, st.phase = phase_;
  // The torso over the supporting foot: both soles shift the other way in its frame.
  double sway = 0;
  if (support_ != Stance::Support::both)
    sway = (support_ == Stance::Support::left ? 1 : -1) * p_.sway * std::sin(M_PI * phase_);
  const double lift = support_ == Stance::Support::both ? 0 : p_.lift * std::sin(M_PI * phase_);
  auto place = [&](Side side, const Foot &f, bool swinging) {
    Eigen::Isometry3d t = stand_sole(side);
    t.pretranslate(Eigen::Vector3d(f.x - p_.lean, f.y - sway, swinging ? lift : 0));
    t.rotate(Eigen::AngleAxisd(f.yaw, Eigen::Vector3d::UnitZ()));
    return t;
  };
  st.left = place(Side::left, left_, support_ == Stance::Support::right);
  st.right = place(Side::right, right_, support_ == Stance::Support::left);
  return st;
}

} // namespace fb::walk
