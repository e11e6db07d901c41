// The articulated Nao (simbody_sim/nao_world.hpp) against what a Nao does: it stands, its joints
// follow their commands within their motors' limits, it falls when its legs go limp (and its IMU
// says so), its mass is the documented one, its feet push the ball, its head carries the camera.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "fb/nao/joints.hpp"
#include "nao_world.hpp"

using namespace fb::sim;
namespace v6 = fb::nao::v6;
using v6::J;

namespace {

constexpr double kCycle = fb::nao::kCycle;

fb::nao::JointVector ones() {
  fb::nao::JointVector s;
  s.fill(1.0);
  return s;
}

} // namespace

TEST(NaoBody, TheMassIsTheDocumentedTotal) {
  NaoWorld w(WorldConfig{});
  EXPECT_NEAR(w.total_mass(), v6::kDocumentedMass, 0.01 * v6::kDocumentedMass);
}

TEST(NaoBody, TheStandingNaoStaysUpForAMinute) {
  WorldConfig c;
  c.ball = {3.0, 0.0}; // out of the way
  NaoWorld w(c);
  w.advance_to(1.0); // settles onto its soles
  const double h0 = w.torso_height();
  EXPECT_GT(h0, 0.28);
  double lo = h0, hi = h0;
  for (double t = 1.0; t < 60.0 + 1e-9; t += 0.5) {
    w.advance_to(t);
    lo = std::min(lo, w.torso_height());
    hi = std::max(hi, w.torso_height());
  }
  EXPECT_LT(hi - lo, 0.01) << "torso height from " << lo << " to " << hi;
  const auto f = w.fsr();
  double kg = 0;
  for (double x : f)
    kg += x;
  EXPECT_NEAR(kg, v6::kDocumentedMass, 0.05 * v6::kDocumentedMass) << "the FSRs carry the robot";
  const auto m = w.imu();
  EXPECT_NEAR(m.accelerometer[2], 9.81, 0.3);
  EXPECT_LT(std::abs(m.angles[0]), 0.05);
}

TEST(NaoBody, AJointFollowsAStepWithinItsSpeedLimitAndSettles) {
  WorldConfig c;
  c.ball = {3.0, 0.0};
  NaoWorld w(c);
  w.advance_to(0.5);
  auto cmd = fb::nao::kStandPosture;
  const std::size_t j = v6::index(J::LShoulderPitch);
  const double from = w.joint_positions()[j], to = from - 1.2;
  cmd[j] = to;
  w.set_joints(cmd, ones(), true);
  const double vmax = v6::kJointSpecs[j].max_speed;
  double prev = from, fastest = 0, t = 0.5;
  for (int k = 0; k < 100; ++k) { // 1.2 s at the LoLA cycle
    t += kCycle;
    w.advance_to(t);
    const double q = w.joint_positions()[j];
    fastest = std::max(fastest, std::abs(q - prev) / kCycle);
    prev = q;
  }
  EXPECT_LE(fastest, vmax * 1.02 + v6::kEncoderStep / kCycle) << "rad/s";
  EXPECT_GT(fastest, 0.3 * vmax) << "it moved at a servo's pace";
  EXPECT_LT(std::abs(w.joint_positions()[j] - to), 2 * M_PI / 180) << "settled within 2 degrees";
}

TEST(NaoBody, LimpLegsCollapseAndTheImuReportsTheFall) {
  WorldConfig c;
  c.ball = {3.0, 0.0};
  NaoWorld w(c);
  w.advance_to(0.5);
  auto stiff = ones();
  for (std::size_t j = v6::index(J::LHipYawPitch); j <= v6::index(J::RAnkleRoll); ++j)
    stiff[j] = 0;
  w.set_joints(fb::nao::kStandPosture, stiff, true);
  double peak_gyro = 0;
  for (double t = 0.5; t < 4.0; t += kCycle) {
    w.advance_to(t);
    const auto m = w.imu();
    peak_gyro = std::max(peak_gyro, std::hypot(m.gyroscope[0], m.gyroscope[1]));
  }
  EXPECT_LT(w.torso_height(), 0.2);
  const auto m = w.imu();
  EXPECT_GT(peak_gyro, 0.5) << "rad/s while it fell";
  // Lying or sitting: the torso is no longer upright, or it is down on the ground.
  EXPECT_TRUE(std::abs(m.angles[0]) > 0.5 || std::abs(m.angles[1]) > 0.5 ||
              w.torso_height() < 0.15);
}

TEST(NaoBody, TheHeadJointsMoveTheCameraAndSoDoesATiltingTorso) {
  WorldConfig c;
  c.ball = {3.0, 0.0};
  NaoWorld w(c);
  w.advance_to(0.5);
  const Frame3 a = w.head();
  w.set_head_target(0.5, 1.0, 0.2, 1.0);
  w.advance_to(1.0);
  const Frame3 b = w.head();
  // The head's forward axis (its rotation's first column) turned left by about the yaw.
  const double ya = std::atan2(a.R[3], a.R[0]), yb = std::atan2(b.R[3], b.R[0]);
  EXPECT_NEAR(yb - ya, 0.5, 0.05);
  // Ankles pitched forward: the whole body leans, and the head with it.
  auto cmd = fb::nao::kStandPosture;
  cmd[v6::index(J::LAnklePitch)] += 0.15;
  cmd[v6::index(J::RAnklePitch)] += 0.15;
  w.set_joints(cmd, ones(), false);
  w.advance_to(2.0);
  const Frame3 d = w.head();
  EXPECT_GT(std::abs(d.p[0] - b.p[0]) + std::abs(d.R[6] - b.R[6]), 0.01)
      << "the head moved with the torso";
}

TEST(NaoBody, AFootDeflectsAPassingBall) {
  WorldConfig c;
  c.ball = {0.45, 0.05}; // rolling straight at the left foot
  c.ball_velocity = {-0.8, 0.0};
  NaoWorld w(c);
  double min_x = 1;
  for (double t = 0; t < 2.0; t += kCycle) {
    w.advance_to(t);
    min_x = std::min(min_x, w.ball()[0]);
  }
  const auto v = w.ball_velocity();
  EXPECT_GT(min_x, -0.05) << "it did not roll through the foot";
  EXPECT_TRUE(v[0] > 0.01 || std::abs(w.ball()[1] - 0.05) > 0.02) << "deflected";
}
