// The walk's kinematics and step generator, without processes (ctest label unit): the legs'
// inverse kinematics inverts their forward kinematics over their ranges, the shared hip joint
// included; the gait stands still at zero, walks at the commanded speed, stops within 2 s, never
// crosses its feet, and asks only for poses the legs can reach.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "fb/nao/nao_v6.hpp"
#include "walk/gait.hpp"
#include "walk/kinematics.hpp"

using namespace fb::walk;
namespace v6 = fb::nao::v6;

namespace {

double angle_between(const Eigen::Isometry3d &a, const Eigen::Isometry3d &b) {
  return Eigen::AngleAxisd(a.linear() * b.linear().transpose()).angle();
}

// A random leg posture inside the ranges, away from the straight knee (where the leg has no depth).
LegAngles random_leg(std::mt19937 &rng, bool left) {
  auto in = [&](v6::J j, double lo_margin, double hi_margin) {
    const auto &s = v6::kJointSpecs[v6::index(j)];
    return std::uniform_real_distribution<double>(s.min + lo_margin, s.max - hi_margin)(rng);
  };
  using J = v6::J;
  LegAngles q;
  q.hip_yaw_pitch = std::uniform_real_distribution<double>(-0.4, 0.4)(rng);
  q.hip_roll = left ? in(J::LHipRoll, 0.1, 0.5) : in(J::RHipRoll, 0.5, 0.1);
  q.hip_pitch = std::uniform_real_distribution<double>(-0.9, 0.2)(rng);
  q.knee = std::uniform_real_distribution<double>(0.3, 1.6)(rng);
  q.ankle_pitch = std::uniform_real_distribution<double>(-0.9, 0.6)(rng);
  q.ankle_roll = std::uniform_real_distribution<double>(-0.2, 0.2)(rng);
  return q;
}

} // namespace

TEST(LegKinematics, TheStandingPostureHasItsSolesApartAndLevelWithEachOther) {
  auto l = Gait::stand_sole(Side::left), r = Gait::stand_sole(Side::right);
  EXPECT_NEAR(l.translation().y(), 0.05, 0.01);
  EXPECT_NEAR(r.translation().y(), -0.05, 0.01);
  EXPECT_NEAR(l.translation().z(), r.translation().z(), 1e-9) << "the same height";
  EXPECT_LT(l.translation().z(), -0.25) << "under the hips, ~0.3 m";
  EXPECT_GT(l.translation().z(), -0.35);
  EXPECT_LT(angle_between(l, r), 1e-9) << "parallel soles";
}

TEST(LegKinematics, InverseKinematicsInvertsTheForwardOverTheRange) {
  std::mt19937 rng(7);
  for (int i = 0; i < 300; ++i) {
    for (Side side : {Side::left, Side::right}) {
      LegAngles q = random_leg(rng, side == Side::left);
      Eigen::Isometry3d target = sole_pose(side, q);
      auto r = solve_leg(side, target, LegAngles{0, 0, -0.45, 0.7, -0.35, 0});
      ASSERT_TRUE(r) << "pose " << i;
      Eigen::Isometry3d got = sole_pose(side, r->q);
      EXPECT_LT((got.translation() - target.translation()).norm(), 1e-3) << i;
      EXPECT_LT(angle_between(got, target), 0.02) << i;
    }
  }
}

TEST(LegKinematics, TheRightLegTakesTheLeftsHipYawPitchAndStillMeetsItsSole) {
  // Turning: the left sole yawed by +a, the right by -a (the mirrored axes of one motor).
  for (double a : {-0.3, -0.1, 0.1, 0.3}) {
    Eigen::Isometry3d l = Gait::stand_sole(Side::left), r = Gait::stand_sole(Side::right);
    l.rotate(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()));
    r.rotate(Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitZ()));
    auto ql = solve_leg(Side::left, l, LegAngles{0, 0, -0.45, 0.7, -0.35, 0});
    ASSERT_TRUE(ql) << a;
    auto qr = solve_leg(Side::right, r, LegAngles{0, 0, -0.45, 0.7, -0.35, 0}, ql->q.hip_yaw_pitch);
    ASSERT_TRUE(qr) << a;
    EXPECT_EQ(qr->q.hip_yaw_pitch, ql->q.hip_yaw_pitch);
    EXPECT_LT(qr->position_error, 1e-3) << a;
    EXPECT_LT(qr->orientation_error, 0.05) << a;
  }
  auto far = Gait::stand_sole(Side::left);
  far.pretranslate(Eigen::Vector3d(0, 0, -0.2)); // 20 cm below what the leg reaches
  EXPECT_FALSE(solve_leg(Side::left, far, LegAngles{0, 0, -0.45, 0.7, -0.35, 0}));
}

TEST(Gait, AtZeroItStandsInTheStandingPosture) {
  Gait g;
  for (int i = 0; i < 100; ++i) {
    Stance s = g.step(0.012, {0, 0, 0});
    EXPECT_EQ(s.support, Stance::Support::both);
    EXPECT_LT((s.left.translation() - Gait::stand_sole(Side::left).translation()).norm(), 1e-12);
  }
}

// The body's speed from the feet: the supporting sole moves back under the torso as fast as the
// torso goes forward over it; the legs are asked the speed times the stride's calibration (what
// the soles' slip takes back, in fb-sim).
TEST(Gait, WalksAtTheCommandedSpeedStopsWithinTwoSecondsAndNeverCrossesItsFeet) {
  for (auto target : std::vector<std::array<double, 3>>{
           {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0.6, -0.5, 0.4}, {-0.5, 0, 0}}) {
    Gait g;
    const double dt = 0.012;
    double x = 0, y = 0, yaw = 0;
    Eigen::Isometry3d last_l = Gait::stand_sole(Side::left), last_r = Gait::stand_sole(Side::right);
    LegAngles seed_l{0, 0, -0.45, 0.7, -0.35, 0}, seed_r = seed_l;
    const int n = int(10 / dt);
    for (int i = 0; i < n; ++i) {
      Stance s = g.step(dt, target);
      ASSERT_GT(s.left.translation().y() - s.right.translation().y(), 0.06) << "crossed at " << i;
      if (i % 24 == 0) { // every 288 ms, all phases over the run (cheap enough for ASan at -O0)
        auto ql = solve_leg(Side::left, s.left, seed_l);
        ASSERT_TRUE(ql) << "left sole out of reach at step " << i;
        auto qr = solve_leg(Side::right, s.right, seed_r, ql->q.hip_yaw_pitch);
        ASSERT_TRUE(qr) << "right sole out of reach at step " << i;
        seed_l = ql->q, seed_r = qr->q;
      }
      // Over the second half (steady): the supporting sole's motion is the body's, reversed.
      if (i > n / 2 && s.support != Stance::Support::both) {
        const auto &now = s.support == Stance::Support::left ? s.left : s.right;
        const auto &was = s.support == Stance::Support::left ? last_l : last_r;
        x -= now.translation().x() - was.translation().x();
        y -= now.translation().y() - was.translation().y();
        yaw -= Eigen::AngleAxisd(now.linear() * was.linear().transpose()).angle() *
               Eigen::AngleAxisd(now.linear() * was.linear().transpose()).axis().z();
      }
      last_l = s.left, last_r = s.right;
    }
    const GaitParams p;
    const double t = (n - n / 2 - 1) * dt;
    // The sway moves the feet sideways and back within each step: over whole seconds it cancels.
    const double sx = target[0] > 0 ? p.stride_forward : p.stride_backward;
    EXPECT_NEAR(x / t, target[0] * p.max_vx * sx, 0.15 * p.max_vx + 0.01) << target[0];
    EXPECT_NEAR(y / t, target[1] * p.max_vy * p.stride_side, 0.15 * p.max_vy + 0.01) << target[1];
    EXPECT_NEAR(yaw / t, target[2] * p.max_w * p.stride_turn, 0.15 * p.max_w + 0.02) << target[2];
    int k = 0;
    while (!g.standing() && k < int(2 / dt))
      g.step(dt, {0, 0, 0}), ++k;
    EXPECT_TRUE(g.standing()) << "still stepping 2 s after the stop";
  }
}
