// Walk: Walk/target [vx, vy, wtheta] (ALMotion's setWalkTargetVelocity fractions, what Turn and
// GoStraight write) into the body's joint commands, every LoLA cycle: the step generator
// (walk/gait.hpp) places the soles, the legs' inverse kinematics (walk/kinematics.hpp) turns them
// into angles, and the gyroscope damps the ankles. Walk/odometry comes from what the legs did
// (the measured joints, the supporting sole's motion), not from the command. A fall (the IMU's
// tilt past fall_angle) is published as Motion/fallen, the joints go soft in a crouch before the
// impact, and nothing walks again until the next activation.
#include <algorithm>
#include <cmath>

#include "fb/component.hpp"
#include "fb/nao/actuators.hpp"
#include "fb/nao/joints.hpp"
#include "walk/gait.hpp"

using namespace fb;
using walk::LegAngles;
using walk::Side;
using J = nao::v6::J;

constexpr walk::GaitParams kGait{}; // the parameters' defaults

class Walk : public Component {
public:
  static Contract contract() {
    return {.name = "Walk",
            .doc = "walks: Walk/target to the legs' joints, balanced (LoLA's 83 Hz)",
            .freq_hz = 1 / nao::kCycle,
            .actuators = {nao::body()}};
  }
  Status on_activate() override {
    gait_ = walk::Gait(gait_params());
    fallen_ = false;
    seed_l_ = seed_r_ = stand_leg();
    last_t_ = now_s();
    odo_ = {0, 0, 0};
    have_support_ = false;
    heading_error_ = 0;
    steps_written_ = 0;
    steps_out_.write(std::int64_t(0));
    fallen_out_.write(false);
    return {};
  }
  void step() override {
    const double t = now_s(), dt = std::clamp(t - last_t_, 1e-3, 0.05);
    last_t_ = t;
    auto angles = angles_.value_or({});
    if (!fallen_ && angles.size() >= 2 &&
        (std::abs(angles[0]) > fall_angle_ || std::abs(angles[1]) > fall_angle_)) {
      fallen_ = true;
      fallen_out_.write(true);
    }
    if (fallen_)
      return protect();
    std::vector<double> target = target_.value_or({});
    target.resize(3, 0.0);
    // Heading hold, walking straight: the heading the gyroscope measures (its rate integrated, at
    // most 0.5 rad) steers the steps back, or the soles' slip in yaw would curve the path. Not
    // while a turn is asked: that loop is the commander's (Turn's P-loop over the ball's
    // bearing), and an integrator inside it would add lag and overshoot to it.
    auto gyro = gyro_.value_or({});
    const bool straight = (target[0] != 0 || target[1] != 0) && target[2] == 0;
    if (!straight)
      heading_error_ = 0;
    else if (gyro.size() >= 3 && std::isfinite(gyro[2]))
      heading_error_ = std::clamp(heading_error_ - gyro[2] * dt, -0.5, 0.5);
    if (straight && max_w_ > 0)
      target[2] += heading_gain_ * heading_error_ / max_w_;
    walk::Stance st = gait_.step(dt, {target[0], target[1], target[2]});
    auto ql = walk::solve_leg(Side::left, st.left, seed_l_);
    auto qr =
        ql ? walk::solve_leg(Side::right, st.right, seed_r_, ql->q.hip_yaw_pitch) : std::nullopt;
    if (ql && qr) // out of reach (never, for the gait's own poses): the last angles stay
      seed_l_ = ql->q, seed_r_ = qr->q;
    nao::JointVector cmd = nao::kStandPosture;
    put(cmd, Side::left, seed_l_);
    put(cmd, Side::right, seed_r_);
    balance(cmd, st, gyro);
    command_.write(std::vector<double>(cmd.begin(), cmd.end()));
    stiffness_.write(std::vector<double>(nao::v6::kJoints, stiffness_p_));
    odometry(st);
    if (gait_.steps() != steps_written_)
      steps_out_.write(std::int64_t(steps_written_ = gait_.steps()));
  }
  void on_deactivate() override {
    command_.write(std::vector<double>(nao::kStandPosture.begin(), nao::kStandPosture.end()));
  }

private:
  walk::GaitParams gait_params() const {
    walk::GaitParams p;
    p.period = period_, p.lift = lift_, p.sway = sway_;
    p.max_vx = max_vx_, p.max_vy = max_vy_, p.max_w = max_w_;
    p.stride_forward = stride_forward_, p.stride_backward = stride_backward_;
    p.stride_side = stride_side_, p.stride_turn = stride_turn_;
    return p;
  }
  static LegAngles stand_leg() { return {0, 0, -0.45, 0.7, -0.35, 0}; }
  static void put(nao::JointVector &cmd, Side s, const LegAngles &q) {
    auto set = [&](J j, double v) { cmd[nao::v6::index(j)] = v; };
    set(J::LHipYawPitch, q.hip_yaw_pitch); // one motor for both legs: the left's
    bool l = s == Side::left;
    set(l ? J::LHipRoll : J::RHipRoll, q.hip_roll);
    set(l ? J::LHipPitch : J::RHipPitch, q.hip_pitch);
    set(l ? J::LKneePitch : J::RKneePitch, q.knee);
    set(l ? J::LAnklePitch : J::RAnklePitch, q.ankle_pitch);
    set(l ? J::LAnkleRoll : J::RAnkleRoll, q.ankle_roll);
  }
  // The gyroscope damps the body's rocking at the ankles (the supporting leg's, or both).
  void balance(nao::JointVector &cmd, const walk::Stance &st,
               const std::vector<double> &gyro) const {
    if (gyro.size() < 3)
      return;
    using S = walk::Stance::Support;
    for (Side s : {Side::left, Side::right}) {
      if ((s == Side::left && st.support == S::right) ||
          (s == Side::right && st.support == S::left))
        continue; // the swinging foot
      bool l = s == Side::left;
      cmd[nao::v6::index(l ? J::LAnklePitch : J::RAnklePitch)] += gyro_pitch_ * gyro[1];
      cmd[nao::v6::index(l ? J::LAnkleRoll : J::RAnkleRoll)] += gyro_roll_ * gyro[0];
    }
  }
  // Falling: a crouch with the arms forward and soft joints, so the impact is taken low and
  // slowly, and no motor pushes against the ground.
  void protect() {
    nao::JointVector cmd = nao::kStandPosture;
    for (J j : {J::LKneePitch, J::RKneePitch})
      cmd[nao::v6::index(j)] = 1.6;
    for (J j : {J::LHipPitch, J::RHipPitch})
      cmd[nao::v6::index(j)] = -0.9;
    for (J j : {J::LShoulderPitch, J::RShoulderPitch})
      cmd[nao::v6::index(j)] = 0.3;
    command_.write(std::vector<double>(cmd.begin(), cmd.end()));
    stiffness_.write(std::vector<double>(nao::v6::kJoints, fallen_stiffness_));
  }
  // The torso's motion over the supporting sole, from the measured joints: what the legs did.
  void odometry(const walk::Stance &st) {
    auto q = position_.value_or({});
    if (q.size() != nao::v6::kJoints || st.support == walk::Stance::Support::both) {
      have_support_ = false;
      return;
    }
    Side s = st.support == walk::Stance::Support::left ? Side::left : Side::right;
    auto at = [&](J j) { return q[nao::v6::index(j)]; };
    bool l = s == Side::left;
    LegAngles m{at(J::LHipYawPitch),
                at(l ? J::LHipRoll : J::RHipRoll),
                at(l ? J::LHipPitch : J::RHipPitch),
                at(l ? J::LKneePitch : J::RKneePitch),
                at(l ? J::LAnklePitch : J::RAnklePitch),
                at(l ? J::LAnkleRoll : J::RAnkleRoll)};
    Eigen::Isometry3d sole = walk::sole_pose(s, m);
    if (have_support_ && s == support_side_) {
      Eigen::Vector3d d = sole.translation() - last_sole_.translation();
      if (d.x() < 0) // the torso went ahead: the soles slip that way (measured in fb-sim)
        d.x() *= odometry_forward_;
      double dyaw = std::atan2(sole.linear()(1, 0), sole.linear()(0, 0)) -
                    std::atan2(last_sole_.linear()(1, 0), last_sole_.linear()(0, 0));
      double c = std::cos(odo_[2]), sn = std::sin(odo_[2]);
      odo_[0] -= c * d.x() - sn * d.y(); // the sole stays: the torso moved the other way
      odo_[1] -= sn * d.x() + c * d.y();
      odo_[2] -= dyaw;
      odometry_out_.write(odo_);
    }
    last_sole_ = sole, support_side_ = s, have_support_ = true;
  }

  // The behaviour's command as its last step left it: the motion layer steps first in a tick, on
  // the body's sensors, and the behaviour after it reads this tick's odometry (B-Human's motion
  // thread takes the cognition's request the same way). Ordered, it would close a cycle: Walk
  // after Turn after FollowBall after Walk (its odometry), and a cycle orders no one.
  Input<std::vector<double>> target_{this,
                                     nao::kWalkTarget,
                                     "[vx, vy, wtheta], fractions of the maxima in [-1, 1]",
                                     {},
                                     Flow::feedback};
  Input<std::vector<double>> position_{this, nao::kJointPosition, "25 rad, LoLA's order"};
  Input<std::vector<double>> gyro_{this, nao::kImuGyroscope, "rad/s, x y z"};
  Input<std::vector<double>> angles_{this, nao::kImuAngles, "roll, pitch, rad"};
  Output<std::vector<double>> command_{this, nao::kJointCommand, "25 rad"};
  Output<std::vector<double>> stiffness_{this, nao::kJointStiffness, "25, 0..1"};
  Output<std::vector<double>> odometry_out_{this, nao::kWalkOdometry,
                                            "[x m, y m, theta rad] since activation, the legs'"};
  Output<std::int64_t> steps_out_{this, "Walk/steps", "steps made since activation"};
  Output<bool> fallen_out_{this, nao::kMotionFallen, "the body fell: soft, and walks no more"};
  Param<double> period_{this, "period", {kGait.period, 0.2, 1.0}, "s, one step"};
  Param<double> lift_{this, "lift", {kGait.lift, 0, 0.05}, "m, the swinging sole's highest"};
  Param<double> sway_{this, "sway", {kGait.sway, 0, 0.05}, "m, the torso over the supporting foot"};
  Param<double> max_vx_{this, "max_vx", {kGait.max_vx, 0, 0.4}, "m/s forward at Walk/target 1"};
  Param<double> max_vy_{this, "max_vy", {kGait.max_vy, 0, 0.2}, "m/s sideways at Walk/target 1"};
  Param<double> max_w_{this, "max_w", {kGait.max_w, 0, 2}, "rad/s turning at Walk/target 1"};
  Param<double> stride_forward_{
      this, "stride_forward", {kGait.stride_forward, 0.5, 2}, "step length over v T, ahead"};
  Param<double> stride_backward_{
      this, "stride_backward", {kGait.stride_backward, 0.5, 2}, "step length over v T, back"};
  Param<double> stride_side_{
      this, "stride_side", {kGait.stride_side, 0.5, 2}, "step length over v T, sideways"};
  Param<double> stride_turn_{
      this, "stride_turn", {kGait.stride_turn, 0.5, 2}, "step's turn over w T"};
  Param<double> odometry_forward_{
      this, "odometry_forward", {0.87, 0.5, 1.5}, "ground over legs' motion, ahead (slip)"};
  Param<double> gyro_pitch_{this, "gyro_pitch", {0.05, -1, 1}, "ankle pitch per rad/s of pitch"};
  Param<double> gyro_roll_{this, "gyro_roll", {0.05, -1, 1}, "ankle roll per rad/s of roll"};
  Param<double> heading_gain_{
      this, "heading_gain", {1.0, 0, 5}, "rad/s of turn per rad the heading is off (gyroscope)"};
  Param<double> stiffness_p_{this, "stiffness", {1.0, 0, 1}, "every joint's while walking"};
  Param<double> fall_angle_{this, "fall_angle", {0.5, 0.1, 1.5}, "tilt that is a fall, rad"};
  Param<double> fallen_stiffness_{this, "fallen_stiffness", {0.1, 0, 1}, "while falling"};
  walk::Gait gait_;
  LegAngles seed_l_ = stand_leg(), seed_r_ = stand_leg();
  bool fallen_ = false, have_support_ = false;
  long steps_written_ = 0;
  double last_t_ = 0, heading_error_ = 0; // rad: asked for minus measured, integrated
  std::vector<double> odo_{0, 0, 0};
  Eigen::Isometry3d last_sole_ = Eigen::Isometry3d::Identity();
  Side support_side_ = Side::left;
};

int main(int argc, char **argv) {
  return run_component<Walk>(argc, argv);
}
