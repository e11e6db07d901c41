// Camera frames as NaoCam delivers them: resolution names, the BGR -> colour-space conversion
// every camera backend (fb-sim, fb-video, a real robot's bridge) applies before publishing, so
// perception sees the same bytes whichever backend is behind Camera/image, and the way back:
// every pixel format to BGR, the one conversion imgdump, the bridge's and the recorder's JPEGs,
// fb-web and BallPerception use.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string_view>

#include "fb/blob.hpp"

namespace fb::nao {

// "640x480" (kVGA), "320x240" (kQVGA), "160x120" (kQQVGA); false for anything else.
bool parse_resolution(std::string_view s, int &width, int &height);

struct FrameLayout {
  PixelFormat format = PixelFormat::bgr8;
  std::uint32_t size = 0, stride = 0;
};

// Converts a BGR image, in place, to colorspace "BGR", "HSV" or "YUV422" (YUYV, 2 bytes per
// pixel: the bytes end up at the front of bgr's buffer). Unknown names stay BGR.
// bgr must be continuous (a blob chunk wrapped in a cv::Mat is).
FrameLayout to_colorspace(cv::Mat &bgr, std::string_view colorspace);

// An image in any of the blackboard's pixel formats as 8-bit BGR (gray8: one channel, as it is):
// a view of px for bgr8 and gray8, else converted into scratch (whose buffer it then is). hsv8 is
// what to_colorspace makes (OpenCV's 8-bit HSV, hue 0..179), yuv422 is YUYV. Empty for none or an
// unknown format. The header must have passed validate_image against px's bytes.
cv::Mat to_bgr(const BlobHeader &h, const std::byte *px, cv::Mat &scratch);

} // namespace fb::nao
