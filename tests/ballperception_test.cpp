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

namespace {

// Where the camera of a test pose looked, for the ground gate (the robot at the origin facing +x;
// the gate only needs the head's joints and the camera).
nao::BallGate gate_at(const nao::CameraModel &cam, double yaw, double pitch, bool bottom) {
  nao::BallGate g;
  g.cam = cam, g.yaw = yaw, g.pitch = pitch, g.bottom = bottom;
  return g;
}

// The pixel-noise field of a frame: the noisy render minus the clean one.
cv::Mat noise_of(std::uint64_t seed) {
  nao::CameraModel cam = nao::CameraModel::v3();
  auto T = nao::camera_pose(0, 0, 0, 0, 0.3, false);
  sim::Look clean, noisy;
  noisy.noise_sigma = 15;
  cv::Mat a, b, d;
  sim::render(cam, T, sim::Field{}, Eigen::Vector3d(1.5, 0, clean.ball_radius), clean, seed, a);
  sim::render(cam, T, sim::Field{}, Eigen::Vector3d(1.5, 0, clean.ball_radius), noisy, seed, b);
  cv::subtract(b, a, d, cv::noArray(), CV_16SC3);
  return d;
}

} // namespace

// The simulator's noise is drawn per frame from its seed: two seeds give independent patterns
// (uncorrelated at every vertical shift, which the old shifted bank was not), of the sigma asked.
TEST(BallPerception, TwoSeedsDrawIndependentNoise) {
  cv::Mat n1 = noise_of(1 * 1000003ULL + 5), n2 = noise_of(2 * 1000003ULL + 5);
  cv::Mat again = noise_of(1 * 1000003ULL + 5);
  EXPECT_EQ(cv::norm(n1, again, cv::NORM_INF), 0) << "one seed, one pattern";
  cv::Scalar mean, sd;
  cv::meanStdDev(n1.reshape(1), mean, sd);
  EXPECT_NEAR(sd[0], 15, 1.0);
  EXPECT_NEAR(mean[0], 0, 0.5);
  // The largest correlation of n1 with n2 shifted by any number of rows (every 4th column).
  double worst = 0;
  for (int s = 0; s < n1.rows / 2; ++s) { // >= 120 rows each: ~20k pairs, chance ~0.01
    double sxy = 0, sxx = 0, syy = 0;
    for (int y = 0; y + s < n1.rows; y += 2)
      for (int x = 0; x < n1.cols * 3; x += 12) {
        double a = n1.ptr<std::int16_t>(y + s)[x], b = n2.ptr<std::int16_t>(y)[x];
        sxy += a * b, sxx += a * a, syy += b * b;
      }
    if (sxx > 0 && syy > 0)
      worst = std::max(worst, std::abs(sxy) / std::sqrt(sxx * syy));
  }
  EXPECT_LT(worst, 0.05) << "two seeds' noise correlates at some row shift";
}

// A dark hall: the ball at 0.5 m and 2 m is found at lighting 0.15 and 0.2 (and 1.6) with noise, by
// the simulated camera's auto-exposure (converged over a few frames, as the sensor's) and, with the
// exposure off, by the brightness floor that follows the frame. The old fixed floor (V >= 70)
// saw neither without exposure control.
TEST(BallPerception, ABallIsSeenInADarkHall) {
  nao::CameraModel cam = nao::CameraModel::v3();
  BallDetector det;
  cv::Mat bgr;
  int found_ae = 0, found_floor = 0, found_old = 0, cases = 0;
  double worst = 0;
  for (double light : {0.15, 0.2, 1.6}) // and a bright hall: the range the issue names
    for (double d : {0.5, 2.0})
      for (bool bottom : {false, true}) {
        if (bottom != (d < 1))
          continue; // the near ball in the bottom camera, the far one in the top
        double pitch = bottom ? 0.3 : 0.35;
        auto T = nao::camera_pose(0, 0, 0, 0.1, pitch, bottom);
        Eigen::Vector3d ball(d, 0.05, nao::kBallRadius);
        nao::BallGate gate = gate_at(cam, 0.1, pitch, bottom);
        auto uv = cam.project(T.inverse() * ball);
        ASSERT_TRUE(uv);
        auto g = cam.normalized(uv->x(), uv->y());
        sim::Look l;
        l.brightness = light, l.noise_sigma = 8;
        sim::AutoExposure ae;
        for (int k = 0; k < 12; ++k) { // the exposure loop settles
          l.gain = ae.gain;
          sim::render(cam, T, sim::Field{}, ball, l, 40 + std::uint64_t(k), bgr);
          ae.update(bgr);
        }
        ++cases;
        BallSeen s = det.detect_bgr(bgr, {}, &gate);
        found_ae += s.seen;
        if (s.seen)
          worst = std::max({worst, std::abs(s.x - g.x()), std::abs(s.y - g.y())});
        if (light < 1) {
          EXPECT_GT(ae.gain, 2.5) << "lighting " << light;
        }
        l.gain = 1, l.noise_sigma = 4; // no exposure control: the raw dark frame
        sim::render(cam, T, sim::Field{}, ball, l, 60, bgr);
        s = det.detect_bgr(bgr, {}, &gate);
        found_floor += s.seen;
        if (s.seen)
          worst = std::max({worst, std::abs(s.x - g.x()), std::abs(s.y - g.y())});
        if (light < 1)
          found_old += det.detect_bgr(bgr, {.faint_contrast = 0, .v_relative = 0}, &gate).seen;
      }
  EXPECT_EQ(found_ae, cases);
  EXPECT_EQ(found_floor, cases);
  EXPECT_EQ(found_old, 0) << "the colour test with the fixed V >= 70 floor";
  EXPECT_LE(worst, 0.03);
}

// The detector as it was before the dark-hall work: a fixed brightness floor, no solidity, no
// allowance for noise (and no gate).
const BallThresholds kToday{
    .v_relative = 0, .min_solidity = 0, .noise_pixels = 0, .faint_noise = 0};

// Noisy dark frames without a ball (noise 15-25, lighting 0.4-0.6, both cameras and fields, the
// head anywhere): the detector as it was finds phantoms in many (on the walls above the horizon,
// sparse specks, warm smudges of noise); with the noise allowance, solidity and the ground gate,
// none.
TEST(BallPerception, NoFalseBallInNoisyDarkFrames) {
  BallDetector det;
  cv::Mat bgr;
  int frames = 0, false_balls = 0, ungated = 0, old_frames = 0, horizon = 0, size = 0;
  sim::Field field_2009;
  field_2009.length = 6, field_2009.width = 4;
  for (const sim::Field &field : {sim::Field{}, field_2009})
    for (bool v4 : {false, true})
      for (double noise : {15.0, 20.0, 25.0})
        for (double blur : {0.0, 1.5, 3.0})
          for (double light : {0.4, 0.5, 0.6})
            for (int k = 0; k < 16; ++k) {
              nao::CameraModel cam = v4 ? nao::CameraModel::v4() : nao::CameraModel::v3();
              sim::Look l;
              l.noise_sigma = noise, l.blur = blur, l.brightness = light;
              double yaw = 0.3 * (k % 4) - 0.5, pitch = -0.6 + 0.07 * k;
              auto Tk = nao::camera_pose(0.2 * k - 1.5, -0.1 * k, 0.4 * k, yaw, pitch, k % 2);
              sim::render(cam, Tk, field, Eigen::Vector3d(-50, -50, l.ball_radius), l,
                          300 + std::uint64_t(frames), bgr);
              ++frames;
              nao::BallGate gate = gate_at(cam, yaw, pitch, k % 2);
              BallSeen s = det.detect_bgr(bgr, {}, &gate);
              false_balls += s.seen;
              horizon += s.rejected_horizon, size += s.rejected_size;
              if (frames % 3 == 0) // a third suffices to show the old detector's phantoms
                ungated += det.detect_bgr(bgr, kToday).seen, ++old_frames;
            }
  EXPECT_EQ(false_balls, 0) << "of " << frames << " frames without a ball";
  EXPECT_GT(ungated, old_frames / 10)
      << "the old detector saw few phantoms: the test proves nothing";
  std::printf("[ BallPerception ] %d noisy dark frames: phantoms in %d of %d by the old detector, "
              "%d of all now; refused %d above the horizon, %d by size\n",
              frames, ungated, old_frames, false_balls, horizon, size);
}

// An orange blob on the wall (the top camera looking level: the image's upper half is above the
// horizon) is refused and counted; the same blob on the carpet at a ball's size is the ball.
TEST(BallPerception, ABlobAboveTheHorizonIsRejectedAndCounted) {
  nao::CameraModel cam = nao::CameraModel::v3();
  auto T = nao::camera_pose(0, 0, 0, 0, 0.0, false);
  cv::Mat bgr;
  sim::render(cam, T, sim::Field{}, Eigen::Vector3d(-50, -50, nao::kBallRadius), sim::Look{}, 1,
              bgr);
  cv::circle(bgr, cv::Point(320, 100), 12, cv::Scalar(0, 110, 255), cv::FILLED);
  nao::BallGate gate = gate_at(cam, 0, 0, false);
  BallDetector det;
  EXPECT_TRUE(det.detect_bgr(bgr, {}).seen) << "without the gate it is a ball";
  BallSeen s = det.detect_bgr(bgr, {}, &gate);
  EXPECT_FALSE(s.seen);
  EXPECT_GE(s.rejected_horizon, 1); // the blob, and the faint search's smudge of it
  EXPECT_EQ(s.rejected_size, 0);
  // A speck of 10 pixels just below the image centre: a ball there (~0.45 / tan(0.05) away,
  // ~9 m) is about that size, so it passes; the same speck at the bottom (1.3 m: a ball there is
  // ~500 pixels) is too small.
  sim::render(cam, T, sim::Field{}, Eigen::Vector3d(-50, -50, nao::kBallRadius), sim::Look{}, 1,
              bgr);
  cv::Mat far = bgr.clone();
  cv::rectangle(far, cv::Rect(318, 262, 4, 3), cv::Scalar(0, 110, 255), cv::FILLED);
  EXPECT_TRUE(det.detect_bgr(far, {}, &gate).seen);
  cv::rectangle(bgr, cv::Rect(318, 440, 4, 3), cv::Scalar(0, 110, 255), cv::FILLED);
  s = det.detect_bgr(bgr, {}, &gate);
  EXPECT_FALSE(s.seen);
  EXPECT_GE(s.rejected_size, 1);
  EXPECT_EQ(s.rejected_horizon, 0);
}
