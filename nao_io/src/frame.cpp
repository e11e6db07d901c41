#include "fb/nao/frame.hpp"

#include <opencv2/imgproc.hpp>

namespace fb::nao {

bool parse_resolution(std::string_view s, int &width, int &height) {
  if (s == "640x480")
    width = 640, height = 480;
  else if (s == "320x240")
    width = 320, height = 240;
  else if (s == "160x120")
    width = 160, height = 120;
  else
    return false;
  return true;
}

FrameLayout to_colorspace(cv::Mat &m, std::string_view cs) {
  const auto w = std::uint32_t(m.cols), h = std::uint32_t(m.rows);
  if (cs == "HSV") {
    cv::cvtColor(m, m, cv::COLOR_BGR2HSV);
    return {PixelFormat::hsv8, w * h * 3, w * 3};
  }
  if (cs == "YUV422") {
    // YUYV as NaoCam delivers it; OpenCV 4.6 only converts the other way. Two pixels share U/V.
    cv::Mat yuv;
    cv::cvtColor(m, yuv, cv::COLOR_BGR2YUV);
    auto *dst = m.data;
    for (int yy = 0; yy < m.rows; ++yy) {
      const auto *row = yuv.ptr<cv::Vec3b>(yy);
      for (int xx = 0; xx + 1 < m.cols; xx += 2) {
        const cv::Vec3b a = row[xx], c = row[xx + 1];
        std::uint8_t *o = dst + (std::size_t(yy) * w + std::size_t(xx)) * 2;
        o[0] = a[0];
        o[1] = std::uint8_t((a[1] + c[1]) / 2);
        o[2] = c[0];
        o[3] = std::uint8_t((a[2] + c[2]) / 2);
      }
    }
    return {PixelFormat::yuv422, w * h * 2, w * 2};
  }
  return {PixelFormat::bgr8, w * h * 3, w * 3};
}

} // namespace fb::nao
