// The articulated Nao (simbody_sim/nao_world.hpp) against what a Nao does: it stands, its joints
// follow their commands within their motors' limits, it falls when its legs go limp (and its IMU
// says so), its mass is the documented one, its feet push the ball, its head carries the camera.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "fb/nao/joints.hpp"
#include "nao_world.hpp"
#include "render.hpp"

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

// Where the ball is in the top camera's frame as the body holds the head: the centroid of the
// orange pixels of a rendered 640x480 image (NaN if none).
cv::Point2d ball_in_image(const NaoWorld &w) {
  const auto cam = fb::nao::CameraModel::v3();
  cv::Mat img(cam.height, cam.width, CV_8UC3);
  const auto b = w.ball();
  render(cam, camera_pose(w.head(), false), Field{}, Eigen::Vector3d(b[0], b[1], b[2]), Look{}, 1,
         img);
  cv::Mat hsv, mask;
  cv::cvtColor(img, hsv, cv::COLOR_BGR2HSV);
  cv::inRange(hsv, cv::Scalar(5, 120, 80), cv::Scalar(25, 255, 255), mask);
  auto m = cv::moments(mask, true);
  if (m.m00 < 5)
    return {NAN, NAN};
  return {m.m10 / m.m00, m.m01 / m.m00};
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
  EXPECT_NEAR(w.right_hip_yaw_pitch(), w.joint_positions()[v6::index(J::LHipYawPitch)], 0.005)
      << "one motor, both hips";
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

TEST(NaoBody, BothHipsYawPitchTogetherOnTheirOneMotor) {
  WorldConfig c;
  c.ball = {3.0, 0.0};
  NaoWorld w(c);
  w.advance_to(0.5);
  auto cmd = fb::nao::kStandPosture;
  cmd[v6::index(J::LHipYawPitch)] = -0.3;
  w.set_joints(cmd, ones(), true);
  double worst = 0;
  for (double t = 0.5; t < 2.0; t += kCycle) {
    w.advance_to(t);
    worst = std::max(
        worst, std::abs(w.right_hip_yaw_pitch() - w.joint_positions()[v6::index(J::LHipYawPitch)]));
  }
  EXPECT_NEAR(w.joint_positions()[v6::index(J::LHipYawPitch)], -0.3, 2 * M_PI / 180);
  EXPECT_LT(worst, 1.5 * M_PI / 180) << "rad apart at worst, while moving under the legs' load";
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

TEST(NaoBody, TheImageMovesWhenTheHeadTurnsAndWhenTheTorsoTilts) {
  WorldConfig c;
  c.ball = {1.2, 0.0}; // on the ground ahead, in the top camera's view at pitch 0.3
  c.head_pitch = 0.3;
  NaoWorld w(c);
  w.advance_to(0.5);
  const cv::Point2d a = ball_in_image(w);
  ASSERT_FALSE(std::isnan(a.x)) << "the ball is in view";
  w.set_head_target(0.15, 1.0, 0.3, 1.0); // the head turns left: the ball goes right
  w.advance_to(1.0);
  const cv::Point2d b = ball_in_image(w);
  ASSERT_FALSE(std::isnan(b.x));
  EXPECT_GT(b.x - a.x, 40) << "px";
  // The ankles lean the whole body forward (slowly: a jerk at the ankles' top speed would throw
  // it on its face), the head's joints unchanged: the ball goes up in the image (the camera looks
  // further down).
  for (int k = 1; k <= 50; ++k) {
    auto cmd = fb::nao::kStandPosture;
    cmd[v6::index(J::LAnklePitch)] -= 0.08 * k / 50;
    cmd[v6::index(J::RAnklePitch)] -= 0.08 * k / 50;
    w.set_joints(cmd, ones(), false);
    w.advance_to(1.0 + k * kCycle);
  }
  w.advance_to(2.0);
  const cv::Point2d d = ball_in_image(w);
  ASSERT_FALSE(std::isnan(d.x));
  EXPECT_LT(d.y - b.y, -20) << "px: the torso's tilt moved the image";
  EXPECT_NEAR(w.head_yaw(), 0.15, 0.02) << "not the head joints";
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
