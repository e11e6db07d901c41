// BallPerception's detector on rendered frames with ground truth: centroid error <= 0.02
// (normalised), detection whenever >= 20 ball pixels are visible, none without the ball.
#include <gtest/gtest.h>

#include <random>

#include "ball_detector.hpp"
#include "fb/nao/camera.hpp"
#include "render.hpp"

using namespace fb;

TEST(BallPerception, CentroidMatchesGroundTruthAndDetectsSmallBalls) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> dist(0.3, 5.0), bear(-0.5, 0.5), pitch(0.0, 0.5),
      yaw(-0.3, 0.3);
  nao::CameraModel cam = nao::CameraModel::v3();
  sim::Field field;
  sim::Look look;
  cv::Mat bgr, hsv;
  BallDetector det;
  int visible = 0, detected = 0, checked = 0;
  double worst = 0;
  for (int k = 0; k < 300; ++k) {
    double d = dist(rng), b = bear(rng);
    Eigen::Vector3d ball(d * std::cos(b), d * std::sin(b), look.ball_radius);
    auto T = nao::camera_pose(0, 0, 0, yaw(rng), pitch(rng), k % 3 == 0);
    sim::render(cam, T, field, ball, look, std::uint64_t(k), bgr);
    cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
    // Both paths: HSV frames thresholded directly, BGR frames through the colour table.
    BallSeen s = k % 2 ? det.detect(hsv, {}) : det.detect_bgr(bgr, {});
    Eigen::Vector3d pc = T.inverse() * ball;
    auto uv = cam.project(pc);
    double r = pc.x() > 0 ? cam.fx() * std::tan(std::asin(look.ball_radius / pc.norm())) : 0;
    // Wholly inside the image and at least 20 px: must be found, centroid within 0.02.
    bool inside = uv && uv->x() - r > 1 && uv->x() + r < cam.width - 2 && uv->y() - r > 1 &&
                  uv->y() + r < cam.height - 2;
    bool no_ball = !uv || uv->x() + r < 0 || uv->x() - r > cam.width || uv->y() + r < 0 ||
                   uv->y() - r > cam.height;
    if (inside && M_PI * r * r >= 20) {
      ++visible;
      detected += s.seen;
      auto g = cam.normalized(uv->x(), uv->y());
      if (s.seen) {
        worst = std::max({worst, std::abs(s.x - g.x()), std::abs(s.y - g.y())});
        ++checked;
      }
    }
    if (no_ball) {
      EXPECT_FALSE(s.seen) << "no ball in view, frame " << k;
    }
  }
  EXPECT_GT(visible, 50);
  EXPECT_EQ(detected, visible) << "every ball of >= 20 px found";
  EXPECT_LE(worst, 0.02) << "worst normalised centroid error over " << checked << " frames";
  std::printf("[ BallPerception ] %d/%d visible balls found, worst centroid error %.4f\n", detected,
              visible, worst);
}

TEST(BallPerception, NoiseSpecksDoNotMoveTheCentroid) {
  nao::CameraModel cam = nao::CameraModel::v3();
  sim::Look look;
  look.noise_sigma = 12;
  cv::Mat bgr, hsv;
  auto T = nao::camera_pose(0, 0, 0, 0, 0.3, false);
  Eigen::Vector3d ball(1.5, 0.3, look.ball_radius);
  sim::render(cam, T, sim::Field{}, ball, look, 7, bgr);
  // A few stray orange specks far from the ball.
  for (int i = 0; i < 5; ++i)
    cv::circle(bgr, cv::Point(40 + 100 * i, 440), 2, cv::Scalar(0, 110, 255), cv::FILLED);
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  BallDetector det;
  auto uv = cam.project(T.inverse() * ball);
  auto g = cam.normalized(uv->x(), uv->y());
  for (BallSeen s : {det.detect(hsv, {}), det.detect_bgr(bgr, {})}) {
    ASSERT_TRUE(s.seen);
    EXPECT_NEAR(s.x, g.x(), 0.02);
    EXPECT_NEAR(s.y, g.y(), 0.02);
  }
}

// The default thresholds (S >= 80, 8 pixels) find a ball 7 m away through blur 4.3, noise 13.6
// and dim light, which S >= 120 and 20 pixels did not; and no false ball in noisy, blurred, dim
// and bright frames of either camera without one.
TEST(BallPerception, DefaultsSeeAFarBlurredBallAndNoFalseOne) {
  nao::CameraModel cam = nao::CameraModel::v3();
  sim::Look look;
  look.blur = 4.3, look.noise_sigma = 13.6, look.brightness = 0.62;
  auto T = nao::camera_pose(0, 0, 0, 0, 0.04, false);
  Eigen::Vector3d ball(7.0, 0, look.ball_radius);
  cv::Mat bgr;
  sim::render(cam, T, sim::Field{}, ball, look, 7, bgr);
  BallDetector det;
  BallSeen s = det.detect_bgr(bgr, {});
  ASSERT_TRUE(s.seen) << s.n << " pixels";
  auto uv = cam.project(T.inverse() * ball);
  auto g = cam.normalized(uv->x(), uv->y());
  EXPECT_NEAR(s.x, g.x(), 0.02);
  EXPECT_NEAR(s.y, g.y(), 0.02);
  EXPECT_FALSE(det.detect_bgr(bgr, {.s_min = 120, .min_pixels = 20, .faint_contrast = 0}).seen)
      << "the old defaults";
  int frames = 0, false_balls = 0;
  sim::Field field_2009;
  field_2009.length = 6, field_2009.width = 4;
  for (const sim::Field &field : {sim::Field{}, field_2009})
    for (bool v4 : {false, true})
      for (double noise : {0.0, 8.0, 15.0})
        for (double blur : {0.0, 2.5, 5.0})
          for (double light : {0.6, 1.0, 1.4})
            for (int k = 0; k < 16; ++k) { // poses: on the field and its edges, looking anywhere
              sim::Look l;
              l.noise_sigma = noise, l.blur = blur, l.brightness = light;
              auto Tk = nao::camera_pose(0.2 * k - 1.5, -0.1 * k, 0.4 * k, 0.3 * (k % 4) - 0.5,
                                         -0.6 + 0.07 * k, k % 2);
              sim::render(v4 ? nao::CameraModel::v4() : cam, Tk, field,
                          Eigen::Vector3d(-50, -50, l.ball_radius), l, 100 + std::uint64_t(k), bgr);
              ++frames;
              false_balls += det.detect_bgr(bgr, {}).seen;
            }
  EXPECT_EQ(false_balls, 0) << "of " << frames << " frames without a ball";
}

// A ball 8 m away through blur 5 keeps neither hue nor saturation: the colour test finds no blob,
// the faint-smudge search (faint_contrast) finds it, with the V4's wider view (a smaller ball),
// noise 15 and lighting 0.8, in front of the carpet (and up to 7 m of the walls), centroid within
// 0.03.
TEST(BallPerception, AFarBallThroughHeavyBlurIsFoundAsAFaintSmudge) {
  BallDetector det;
  cv::Mat bgr;
  int frames = 0, colour = 0, faint = 0;
  double worst = 0;
  for (double d : {6.0, 7.0, 8.0})
    for (bool walls_behind : {false, true})
      for (int k = 0; k < 6; ++k) {
        if (walls_behind && d > 7)
          continue; // the walls are colder than the carpet: 8 m before them is found half the time
        nao::CameraModel cam = k % 2 ? nao::CameraModel::v4() : nao::CameraModel::v3();
        sim::Field field;
        field.length = walls_behind ? 2 * d : 30, field.width = walls_behind ? 10 : 30;
        sim::Look l;
        l.blur = 5, l.noise_sigma = 15, l.brightness = 0.8;
        auto T = nao::camera_pose(0, 0, 0, -0.25 + 0.1 * k, 0.02 * k, false);
        Eigen::Vector3d ball(d, 0, l.ball_radius);
        sim::render(cam, T, field, ball, l, 200 + std::uint64_t(k), bgr);
        ++frames;
        colour += det.detect_bgr(bgr, {.faint_contrast = 0}).seen;
        BallSeen s = det.detect_bgr(bgr, {});
        faint += s.seen;
        auto uv = cam.project(T.inverse() * ball);
        auto g = cam.normalized(uv->x(), uv->y());
        if (s.seen)
          worst = std::max({worst, std::abs(s.x - g.x()), std::abs(s.y - g.y())});
      }
  EXPECT_LE(colour, frames / 4) << "the colour test alone";
  EXPECT_GE(faint, frames * 9 / 10) << "of " << frames;
  EXPECT_LE(worst, 0.03);
  std::printf("[ BallPerception ] far blurred balls: colour %d, with the faint search %d of %d, "
              "worst centroid error %.3f\n",
              colour, faint, frames, worst);
}
