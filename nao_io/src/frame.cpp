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
    // YUYV as NaoCam and V4L2 deliver it: BT.601 in video range (Y 16..235, Cb/Cr 16..240), the
    // range OpenCV's COLOR_YUV2BGR_YUYV (to_bgr) decodes; two pixels share Cb/Cr. (OpenCV 4.6
    // converts only the other way, and its COLOR_BGR2YUV is full range: up to 28 grey levels off.)
    auto *dst = m.data;
    for (int yy = 0; yy < m.rows; ++yy) {
      const auto *row = m.ptr<cv::Vec3b>(yy);
      std::uint8_t *o = dst + std::size_t(yy) * w * 2;
      for (int xx = 0; xx + 1 < m.cols; xx += 2, o += 4) {
        const cv::Vec3b a = row[xx], c = row[xx + 1]; // read both before the bytes are written
        auto luma = [](const cv::Vec3b &p) {          // p is B, G, R
          return 16.0 + (65.481 * p[2] + 128.553 * p[1] + 24.966 * p[0]) / 255.0;
        };
        const double b = (a[0] + c[0]) / 2.0, g = (a[1] + c[1]) / 2.0, r = (a[2] + c[2]) / 2.0;
        const double cb = 128.0 + (-37.797 * r - 74.203 * g + 112.0 * b) / 255.0;
        const double cr = 128.0 + (112.0 * r - 93.786 * g - 18.214 * b) / 255.0;
        o[0] = cv::saturate_cast<std::uint8_t>(luma(a));
        o[1] = cv::saturate_cast<std::uint8_t>(cb);
        o[2] = cv::saturate_cast<std::uint8_t>(luma(c));
        o[3] = cv::saturate_cast<std::uint8_t>(cr);
      }
    }
    return {PixelFormat::yuv422, w * h * 2, w * 2};
  }
  return {PixelFormat::bgr8, w * h * 3, w * 3};
}

cv::Mat to_bgr(const BlobHeader &h, const std::byte *px, cv::Mat &scratch) {
  auto *p = const_cast<std::byte *>(px); // read only: cv::Mat has no const view
  const int w = int(h.width), hh = int(h.height);
  switch (h.format) {
  case PixelFormat::gray8:
    return cv::Mat(hh, w, CV_8UC1, p, h.stride);
  case PixelFormat::bgr8:
    return cv::Mat(hh, w, CV_8UC3, p, h.stride);
  case PixelFormat::rgb8:
    cv::cvtColor(cv::Mat(hh, w, CV_8UC3, p, h.stride), scratch, cv::COLOR_RGB2BGR);
    return scratch;
  case PixelFormat::hsv8: // not COLOR_HSV2BGR_FULL: our hue is 0..179 (COLOR_BGR2HSV's)
    cv::cvtColor(cv::Mat(hh, w, CV_8UC3, p, h.stride), scratch, cv::COLOR_HSV2BGR);
    return scratch;
  case PixelFormat::yuv422:
    cv::cvtColor(cv::Mat(hh, w, CV_8UC2, p, h.stride), scratch, cv::COLOR_YUV2BGR_YUYV);
    return scratch;
  default:
    return {};
  }
}

} // namespace fb::nao
