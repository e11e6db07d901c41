// Frames both ways (fb/nao/frame.hpp): every pixel format a backend publishes comes back to the
// BGR it was made from, within what the format keeps (HSV's 8-bit hue, YUYV's shared chroma).
// imgdump, the bridge's and the recorder's JPEGs, fb-web and BallPerception all use this one path.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "fb/nao/frame.hpp"

using namespace fb;

namespace {

// Blocks of the colours a Nao's camera meets (ball, carpet, lines, goals, dark, grey), each two
// pixels wide so a YUYV pair shares one colour.
cv::Mat palette() {
  const cv::Vec3b colours[] = {{0, 110, 255}, {40, 160, 40},   {255, 255, 255}, {0, 0, 0},
                               {200, 50, 30}, {128, 128, 128}, {30, 200, 220},  {90, 20, 140}};
  cv::Mat m(8, 64, CV_8UC3);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x)
      m.at<cv::Vec3b>(y, x) = colours[(x / 8 + y) % 8];
  return m;
}

// The largest difference in any channel of any pixel.
int worst(const cv::Mat &a, const cv::Mat &b) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  double mx = 0;
  cv::minMaxLoc(d.reshape(1), nullptr, &mx);
  return int(mx);
}

BlobHeader header(const cv::Mat &m, PixelFormat f, std::uint32_t stride) {
  return {std::uint32_t(m.rows) * stride,
          std::uint32_t(m.cols),
          std::uint32_t(m.rows),
          stride,
          f,
          0,
          0,
          0};
}

struct Case {
  const char *colorspace;
  PixelFormat format;
  int tolerance; // grey levels
};

} // namespace

TEST(Frame, EveryColourSpaceComesBackToItsBgr) {
  for (const Case c : {Case{"BGR", PixelFormat::bgr8, 0}, Case{"HSV", PixelFormat::hsv8, 6},
                       Case{"YUV422", PixelFormat::yuv422, 6}}) {
    const cv::Mat bgr = palette();
    cv::Mat frame = bgr.clone();
    const nao::FrameLayout lay = nao::to_colorspace(frame, c.colorspace);
    ASSERT_EQ(lay.format, c.format) << c.colorspace;
    cv::Mat scratch;
    const cv::Mat back = nao::to_bgr(header(bgr, lay.format, lay.stride),
                                     reinterpret_cast<const std::byte *>(frame.data), scratch);
    ASSERT_EQ(back.type(), CV_8UC3) << c.colorspace;
    EXPECT_LE(worst(back, bgr), c.tolerance) << c.colorspace;
  }
}

TEST(Frame, RgbAndGrayComeBackAsTheyWere) {
  const cv::Mat bgr = palette();
  cv::Mat rgb, gray, scratch;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  cv::Mat back = nao::to_bgr(header(rgb, PixelFormat::rgb8, std::uint32_t(rgb.step[0])),
                             reinterpret_cast<const std::byte *>(rgb.data), scratch);
  EXPECT_EQ(worst(back, bgr), 0) << "rgb8: channels swapped back";
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  back = nao::to_bgr(header(gray, PixelFormat::gray8, std::uint32_t(gray.step[0])),
                     reinterpret_cast<const std::byte *>(gray.data), scratch);
  ASSERT_EQ(back.type(), CV_8UC1);
  EXPECT_EQ(worst(back, gray), 0);
  EXPECT_EQ(back.data, gray.data) << "gray8 and bgr8 are views, not copies";
  EXPECT_TRUE(
      nao::to_bgr(header(gray, PixelFormat::none, 64), gray.ptr<std::byte>(), scratch).empty());
}

// The hue range is OpenCV's 8-bit one (0..179): read as the full range (0..255), as fb-imgdump
// once did, the orange ball comes back another colour.
TEST(Frame, HsvIsReadWithTheHueRangeItWasMadeWith) {
  cv::Mat orange(2, 2, CV_8UC3, cv::Scalar(0, 110, 255)), hsv = orange.clone(), wrong, scratch;
  nao::to_colorspace(hsv, "HSV");
  cv::cvtColor(hsv, wrong, cv::COLOR_HSV2BGR_FULL);
  EXPECT_GT(worst(wrong, orange), 20) << "the old reading is detectably wrong";
  const cv::Mat back = nao::to_bgr(header(hsv, PixelFormat::hsv8, 6),
                                   reinterpret_cast<const std::byte *>(hsv.data), scratch);
  EXPECT_LE(worst(back, orange), 6);
}
