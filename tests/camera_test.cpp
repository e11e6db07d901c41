// fb-camera, the real process, on what this machine has: no V4L2 device (its kernel has no
// media drivers, so neither vivid nor v4l2loopback), hence recorded raw YUYV streams through the
// same backend after the source (camera_backend.cpp). Checked: the colour spaces (YUV422 byte for
// byte as recorded), the resolution and camera switches, the capture stamp; the V4L2 source only
// as far as refusing what is not a capture device and waiting for a device not there yet.
#include "fb_test_util.hpp"

#include <fcntl.h>
#include <fstream>
#include <opencv2/imgproc.hpp>

#include "fb/nao/frame.hpp"

using namespace fb;
using namespace fbtest;
using namespace std::chrono_literals;

namespace {

// A 640x480 scene as a YUYV frame: a green field, an orange disc at (400, 300) (top), or all blue
// (bottom).
std::string yuyv_frame(bool bottom) {
  cv::Mat m(480, 640, CV_8UC3, bottom ? cv::Scalar(200, 60, 20) : cv::Scalar(40, 140, 40));
  if (!bottom)
    cv::circle(m, {400, 300}, 40, cv::Scalar(0, 110, 255), cv::FILLED);
  auto lay = nao::to_colorspace(m, "YUV422");
  return {reinterpret_cast<const char *>(m.data), lay.size};
}

struct CameraSession {
  Fbd fbd;
  Blackboard bb = fbd.attach("tester");
  std::string top = "/tmp/" + unique_name("top") + ".yuv",
              bottom = "/tmp/" + unique_name("bottom") + ".yuv";
  Child camera;
  CameraSession() {
    std::ofstream(top, std::ios::binary) << yuyv_frame(false) << yuyv_frame(false);
    std::ofstream(bottom, std::ios::binary) << yuyv_frame(true);
    camera = Child({bin("fb-camera"), "-b", fbd.name(), "--replay", top, "--replay-bottom", bottom,
                    "--size", "640x480"});
  }
  ~CameraSession() {
    unlink(top.c_str());
    unlink(bottom.c_str());
  }
  // The next frame (header and bytes) that satisfies ok.
  bool next_frame(const std::function<bool(const BlobHeader &, const std::string &)> &ok,
                  BlobHeader &h, std::string &bytes) {
    return eventually(
        [&] {
          auto img = bb.find("Camera/image");
          if (!img)
            return false;
          auto v = bb.view(*img);
          if (!v || !v->valid())
            return false;
          h = v->header();
          bytes.assign(reinterpret_cast<const char *>(v->data().data()), v->data().size());
          return ok(h, bytes);
        },
        10s);
  }
  static cv::Vec3b bgr_at(const BlobHeader &h, const std::string &bytes, int x, int y) {
    cv::Mat scratch;
    cv::Mat m = nao::to_bgr(h, reinterpret_cast<const std::byte *>(bytes.data()), scratch);
    return m.at<cv::Vec3b>(y, x);
  }
};

bool orange(cv::Vec3b p) {
  return p[2] > 200 && p[1] > 70 && p[1] < 150 && p[0] < 60;
}

} // namespace

// BGR by default, the disc orange where it was recorded; YUV422 is the recording byte for byte
// (the one copy); 320x240 scales it; the bottom camera is the other stream; the stamp is the
// capture's, on the blackboard clock.
TEST(FbCamera, ARecordedStreamHonoursColourSpaceResolutionAndTheCameraSwitch) {
  CameraSession s;
  BlobHeader h;
  std::string px;
  ASSERT_TRUE(s.next_frame([](auto &x, auto &) { return x.format == PixelFormat::bgr8; }, h, px));
  EXPECT_EQ(h.width, 640u);
  EXPECT_EQ(h.height, 480u);
  EXPECT_TRUE(orange(CameraSession::bgr_at(h, px, 400, 300)));
  EXPECT_FALSE(orange(CameraSession::bgr_at(h, px, 50, 50)));
  EXPECT_LE(h.capture_ns, s.bb.now_ns());
  EXPECT_GT(h.capture_ns + 1'000'000'000ull, s.bb.now_ns()) << "stamped when captured";
  EXPECT_EQ(std::get<std::string>(s.bb.get("Camera/model")->value), "v6");

  ASSERT_TRUE(s.bb.set("Camera/colorspace", Value{std::string("YUV422")}));
  ASSERT_TRUE(s.next_frame([](auto &x, auto &) { return x.format == PixelFormat::yuv422; }, h, px));
  EXPECT_EQ(px, yuyv_frame(false)) << "YUV422 is the recorded frame, byte for byte";

  ASSERT_TRUE(s.bb.set("Camera/colorspace", Value{std::string("HSV")}));
  ASSERT_TRUE(s.bb.set("Camera/resolution", Value{std::string("320x240")}));
  ASSERT_TRUE(s.next_frame(
      [](auto &x, auto &) { return x.width == 320 && x.format == PixelFormat::hsv8; }, h, px));
  EXPECT_EQ(h.height, 240u);
  EXPECT_TRUE(orange(CameraSession::bgr_at(h, px, 200, 150))) << "scaled, the disc where it was";

  ASSERT_TRUE(s.bb.set("Camera/active", Value{std::string("bottom")}));
  ASSERT_TRUE(s.next_frame(
      [](auto &x, auto &bytes) {
        return x.width == 320 && x.format == PixelFormat::hsv8 &&
               CameraSession::bgr_at(x, bytes, 0, 0)[0] > 150; // blue: the bottom stream
      },
      h, px))
      << "the bottom camera's frames";
  EXPECT_EQ(waitpid(s.camera.pid, nullptr, WNOHANG), 0) << "fb-camera runs";
}

// What is not a V4L2 capture device is one line and exit 1; a device not there yet is waited for
// (one line), and fbd's end ends the wait (4); a recording of the wrong size is one line, 1.
TEST(FbCamera, NotACameraIsOneLineAndAMissingOneIsWaitedFor) {
  Fbd fbd;
  auto r = run_capture({bin("fb-camera"), "-b", fbd.name(), "--top", "/dev/null"}, 10s);
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("/dev/null is not a V4L2 capture device that streams"), std::string::npos)
      << r.err;
  const std::string odd = "/tmp/" + unique_name("odd") + ".yuv";
  std::ofstream(odd) << "not a whole frame";
  r = run_capture({bin("fb-camera"), "-b", fbd.name(), "--replay", odd}, 10s);
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("expected whole 640x480 YUYV frames (614400 bytes each), got 17 bytes"),
            std::string::npos)
      << r.err;
  unlink(odd.c_str());

  Fbd other;
  const std::string log = "/tmp/" + unique_name("camlog") + ".txt";
  int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  Child waiting({bin("fb-camera"), "-b", other.name(), "--top", "/tmp/no-such-camera"}, fd);
  close(fd);
  ASSERT_TRUE(eventually([&] {
    return slurp_file(log).find("waiting for /tmp/no-such-camera: no such device") !=
           std::string::npos;
  })) << slurp_file(log);
  other.stop(SIGKILL);
  EXPECT_EQ(exit_code(waiting.wait(10s)), 4) << slurp_file(log);
  remove_segment(other.name());
  unlink(log.c_str());
}
