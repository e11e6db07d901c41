// Camera frames as NaoCam delivers them: resolution names and the BGR -> colour-space conversion
// every camera backend (fb-sim, fb-video, a real robot's bridge) applies before publishing, so
// perception sees the same bytes whichever backend is behind Camera/image.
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

} // namespace fb::nao
