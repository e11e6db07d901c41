// The `video` backend (fb-video): footage instead of the simulator. Perception runs on it
// unchanged, in every colour space, and the motion commands components write are recorded, not
// executed. The footage is rendered here (the sim's renderer, so the ball's position is known)
// and written as an MJPEG AVI by OpenCV, then read back by fb-video like any camera file.
#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/videoio.hpp>

#include "fb/activation.hpp"
#include "fb/nao/camera.hpp"
#include "fb_test_util.hpp"
#include "render.hpp"

using namespace fb;
using namespace fbtest;

namespace {

// 10 frames without the ball (it is behind the camera), then 20 with it ahead and to the left.
constexpr int kEmpty = 10, kFrames = 30;
const Eigen::Vector3d kBall(1.5, 0.3, sim::Look{}.ball_radius);

std::string make_footage(const std::string &path, Eigen::Vector2d &truth) {
  nao::CameraModel cam = nao::CameraModel::v3();
  auto T = nao::camera_pose(0, 0, 0, 0, 0.3, false);
  cv::VideoWriter vw(path, cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30,
                     cv::Size(cam.width, cam.height));
  if (!vw.isOpened())
    return "cannot write " + path;
  cv::Mat bgr;
  for (int k = 0; k < kFrames; ++k) {
    Eigen::Vector3d ball = k < kEmpty ? Eigen::Vector3d(-1.5, 0, kBall.z()) : kBall;
    sim::render(cam, T, sim::Field{}, ball, sim::Look{}, std::uint64_t(k), bgr);
    vw.write(bgr);
  }
  auto uv = cam.project(T.inverse() * kBall);
  if (!uv)
    return "ball not in view";
  truth = cam.normalized(uv->x(), uv->y());
  return "";
}

} // namespace

TEST(VideoBackend, PerceptionRunsOnFootageAndCommandsAreRecorded) {
  std::string dir = "/tmp/" + unique_name("video");
  ASSERT_EQ(system(("mkdir -p " + dir).c_str()), 0);
  std::string avi = dir + "/ball.avi", csv = dir + "/commands.csv";
  Eigen::Vector2d truth;
  ASSERT_EQ(make_footage(avi, truth), "");
  Fbd fbd({"--clock", "external"});
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("test");
  pid_t bp = spawn({bin("fb-ballperception"), "-b", fbd.name()});
  pid_t head = spawn({bin("fb-head"), "-b", fbd.name()});
  for (const char *n : {"BallPerception", "Head"})
    ASSERT_TRUE(eventually([&] { return component(bb, n).ok(); })) << n << " registers";
  ASSERT_TRUE(bb.connect("BallPerception/x", "Head/pan"));
  ASSERT_TRUE(bb.connect("BallPerception/y", "Head/tilt"));
  ASSERT_TRUE(activate(bb, "BallPerception", "test", true));
  ASSERT_TRUE(activate(bb, "Head", "test", true));
  auto video = [&](std::vector<std::string> extra) {
    std::vector<std::string> argv{bin("fb-video"), "-b", fbd.name(), "--source", avi,
                                  "--fps",         "10", "--record", csv};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return run_capture(argv, std::chrono::milliseconds(60000));
  };
  auto num = [&](const char *n) {
    auto s = bb.get(n);
    return s && s->seq ? std::visit(
                             [](auto &v) -> double {
                               if constexpr (std::is_arithmetic_v<std::decay_t<decltype(v)>>)
                                 return double(v);
                               else
                                 return NAN;
                             },
                             s->value)
                       : NAN;
  };

  // The empty part: BallPerception steps on every frame (10 Hz, lockstep) and sees nothing.
  auto r = video({"--frames", std::to_string(kEmpty)});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(num("Video/frames"), kEmpty);
  // (its first tick is one period after activation, when the clock has moved to the 2nd frame)
  EXPECT_GE(num("BallPerception/stats/steps"), kEmpty - 1);
  EXPECT_EQ(num("BallPerception/n"), 0);
  EXPECT_FALSE(std::get<bool>(bb.get("BallPerception/seen")->value));

  // The whole file: the ball is found where the camera model puts it (JPEG costs some accuracy).
  r = video({});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(num("Video/frames"), kFrames) << "the file ends: fb-video stops";
  EXPECT_TRUE(std::get<bool>(bb.get("BallPerception/seen")->value));
  EXPECT_NEAR(num("BallPerception/x"), truth.x(), 0.03);
  EXPECT_NEAR(num("BallPerception/y"), truth.y(), 0.03);
  EXPECT_LT(num("BallPerception/x"), 0) << "ball to the left: x < 0";
  // Head chased it: its commands were recorded, and not executed (nothing moves in a video).
  EXPECT_GT(num("Video/commands"), 0);
  std::string log = slurp_file(csv);
  EXPECT_NE(log.find("HeadYaw/velocity"), std::string::npos) << log;
  EXPECT_NE(log.find(",Head,"), std::string::npos) << "the writer is recorded: " << log;
  EXPECT_EQ(num("HeadYaw/position"), 0.0);
  EXPECT_EQ(num("HeadPitch/position"), 0.0);

  // The real Nao's native colour space: same answer.
  ASSERT_TRUE(bb.set("Camera/colorspace", std::string("YUV422")));
  r = video({"--frames", std::to_string(kEmpty + 5)});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(bb.view(bb.find("Camera/image").value())->header().format, PixelFormat::yuv422);
  EXPECT_TRUE(std::get<bool>(bb.get("BallPerception/seen")->value));
  EXPECT_NEAR(num("BallPerception/x"), truth.x(), 0.03);

  for (pid_t k : {bp, head}) {
    kill(k, SIGTERM);
    EXPECT_NE(wait_exit(k), -1);
  }
  (void)system(("rm -rf " + dir).c_str());
}

TEST(VideoBackend, BadSourceIsNamed) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto r = run_capture({bin("fb-video"), "-b", fbd.name(), "--source", "/nonexistent/clip.avi"});
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("--source '/nonexistent/clip.avi'"), std::string::npos) << r.err;
  r = run_capture({bin("fb-video"), "-b", fbd.name(), "--source", "x.avi", "--head-pitch", "3"});
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.err.find("--head-pitch"), std::string::npos) << r.err;
}
