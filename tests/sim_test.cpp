// The simulated Nao: Simbody physics (ball rolls and stops, walk limits, head limits, pushing the
// ball, determinism) and the OpenCV camera against the analytic projection.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "fb/nao/camera.hpp"
#include "fb/nao/io.hpp"
#include "render.hpp"
#include "world.hpp"

using namespace fb;
using namespace fb::sim;

namespace {
double speed(const std::array<double, 3> &v) {
  return std::hypot(v[0], v[1]);
}
} // namespace

TEST(SimWorld, ABallReleasedWithASpeedRollsAndStops) {
  WorldConfig c;
  c.robot = {-2, 2, 0};
  c.ball = {0, 0};
  c.ball_velocity = {0.6, 0};
  World w(c);
  w.advance_to(0.5);
  EXPECT_GT(speed(w.ball_velocity()), 0.2) << "still rolling at 0.5 s";
  w.advance_to(6.0);
  EXPECT_LT(speed(w.ball_velocity()), 0.01) << "stopped";
  double x = w.ball()[0];
  EXPECT_GT(x, 0.3);
  EXPECT_LT(x, 2.0);
  EXPECT_NEAR(w.ball()[2], c.ball_radius, 2e-3) << "on the ground, not sunk or bouncing";
  EXPECT_NEAR(w.ball()[1], 0.0, 0.01) << "straight";
}

TEST(SimWorld, TheRobotReachesACommandedVelocityWithinItsLimits) {
  WorldConfig c;
  c.ball = {4, 4};
  World w(c);
  w.set_walk(1, 0, 0);
  w.advance_to(2.0);
  EXPECT_NEAR(w.robot_velocity()[0], c.walk.vx_max, 1e-9);
  double ramp = c.walk.vx_max / c.walk.a_lin; // time to reach it
  EXPECT_NEAR(w.robot().x, c.walk.vx_max * (2.0 - ramp / 2), 0.02);
  EXPECT_NEAR(w.robot().y, 0.0, 1e-6);
  w.set_walk(5, 0, -3); // out of range: clamped and counted
  EXPECT_EQ(w.clamped(), 2);
  w.advance_to(4.0);
  EXPECT_NEAR(w.robot_velocity()[0], c.walk.vx_max, 1e-9);
  EXPECT_NEAR(w.robot_velocity()[2], -c.walk.w_max, 1e-9);
  w.set_walk(0, 0, 0);
  w.advance_to(6.0);
  auto p = w.robot();
  w.advance_to(7.0);
  EXPECT_NEAR(w.robot().x, p.x, 1e-9) << "stopped";
}

TEST(SimWorld, TheHeadNeverExceedsItsLimitsOrSpeeds) {
  WorldConfig c;
  World w(c);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-20, 20);
  double py = w.head_yaw(), pp = w.head_pitch();
  for (int k = 1; k <= 300; ++k) {
    if (k % 7 == 0)
      w.set_head_target(u(rng), 1.0, u(rng) / 10, 0.5);
    else
      w.set_head_velocity(u(rng), u(rng));
    w.advance_to(k * 0.01);
    double y = w.head_yaw(), p = w.head_pitch();
    ASSERT_GE(y, nao::kHeadYawMin);
    ASSERT_LE(y, nao::kHeadYawMax);
    ASSERT_GE(p, nao::kHeadPitchMin);
    ASSERT_LE(p, nao::kHeadPitchMax);
    ASSERT_LE(std::abs(y - py), nao::kHeadYawMaxSpeed * 0.01 + 1e-9) << k;
    ASSERT_LE(std::abs(p - pp), nao::kHeadPitchMaxSpeed * 0.01 + 1e-9) << k;
    py = y;
    pp = p;
  }
  EXPECT_GT(w.clamped(), 100) << "the wild commands were clamped and counted";
}

TEST(SimWorld, TheRobotPushesTheBallWhenItWalksIntoIt) {
  WorldConfig c;
  c.ball = {0.35, 0.0};
  World w(c);
  w.set_walk(0.6, 0, 0);
  w.advance_to(6.0); // contact at ~2.5 s, then ~0.3 m of pushing
  EXPECT_GT(w.ball()[0], 0.55) << "pushed forward by the shins";
  EXPECT_GT(w.ball()[0], w.robot().x + 0.05) << "stays in front";
}

TEST(SimWorld, TheSameCommandsGiveTheSameTrajectory) {
  auto run = [] {
    WorldConfig c;
    c.ball = {0.5, 0.1};
    c.ball_velocity = {-0.2, 0.3};
    World w(c);
    std::vector<double> traj;
    for (int k = 1; k <= 200; ++k) {
      w.set_walk(std::sin(k * 0.05), 0, std::cos(k * 0.03));
      w.advance_to(k * 0.02);
      auto b = w.ball();
      auto r = w.robot();
      traj.insert(traj.end(), {b[0], b[1], r.x, r.y, r.theta});
    }
    return traj;
  };
  EXPECT_EQ(run(), run()) << "bitwise identical";
}

namespace {
// Orange pixels' centroid in pixels; n = count.
cv::Point2d orange_centroid(const cv::Mat &bgr, int &n) {
  cv::Mat hsv, mask;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  cv::inRange(hsv, cv::Scalar(5, 120, 80), cv::Scalar(25, 255, 255), mask);
  auto m = cv::moments(mask, true);
  n = int(m.m00);
  return n ? cv::Point2d(m.m10 / m.m00, m.m01 / m.m00) : cv::Point2d(-1, -1);
}
} // namespace

TEST(SimCamera, ABallRendersAtItsAnalyticProjection) {
  nao::CameraModel cam = nao::CameraModel::v3();
  Field f;
  Look look;
  cv::Mat img;
  struct Case {
    double x, y, theta, yaw, pitch, bx, by;
  } cases[] = {{0, 0, 0, 0, 0.3, 1.5, 0.0},
               {0, 0, 0, 0.3, 0.2, 1.2, 0.5},
               {1, -1, 0.7, -0.2, 0.4, 2.0, 0.0},
               {0, 0, 0, 0, 0.1, 3.0, -0.4},
               {0, 0, 0, 0.0, 0.5, 0.8, 0.1}};
  for (auto &c : cases) {
    auto T = nao::camera_pose(c.x, c.y, c.theta, c.yaw, c.pitch, false);
    Eigen::Vector3d ball(c.bx, c.by, look.ball_radius);
    render(cam, T, f, ball, look, 1, img);
    auto uv = cam.project(T.inverse() * ball);
    ASSERT_TRUE(uv);
    int n;
    auto cen = orange_centroid(img, n);
    ASSERT_GT(n, 20) << "ball visible";
    EXPECT_NEAR(cen.x, uv->x(), 1.0) << c.bx << "," << c.by;
    EXPECT_NEAR(cen.y, uv->y(), 1.0) << c.bx << "," << c.by;
    double r = cam.fx() * std::tan(std::asin(look.ball_radius / (T.inverse() * ball).norm()));
    EXPECT_NEAR(n, M_PI * r * r, 0.15 * M_PI * r * r + 10) << "apparent size";
  }
}

TEST(SimCamera, ABallBehindTheCameraIsNotDrawnAndTheFieldIs) {
  nao::CameraModel cam = nao::CameraModel::v4();
  cv::Mat img;
  auto T = nao::camera_pose(0, 0, 0, 0, 0.3, false);
  render(cam, T, Field{}, Eigen::Vector3d(-1.0, 0, 0.0325), Look{}, 1, img);
  int n;
  orange_centroid(img, n);
  EXPECT_EQ(n, 0);
  // Looking down at the field: the lower half of the image is green carpet.
  cv::Vec3b px = img.at<cv::Vec3b>(cam.height - 5, cam.width / 2);
  EXPECT_GT(px[1], px[0] + 30);
  EXPECT_GT(px[1], px[2] + 30);
}

TEST(SimCamera, TheTopCameraLosesANearBallAndTheBottomCameraSeesIt) {
  auto cam = nao::CameraModel::v4();
  cv::Mat img;
  Eigen::Vector3d ball(0.3, 0, 0.0325);
  int n_top, n_bottom;
  render(cam, nao::camera_pose(0, 0, 0, 0, nao::kHeadPitchMax, false), Field{}, ball, Look{}, 1,
         img);
  orange_centroid(img, n_top);
  render(cam, nao::camera_pose(0, 0, 0, 0, 0.2, true), Field{}, ball, Look{}, 1, img);
  orange_centroid(img, n_bottom);
  EXPECT_EQ(n_top, 0) << "0.3 m ahead is below the top camera even at full pitch";
  EXPECT_GT(n_bottom, 100);
}
