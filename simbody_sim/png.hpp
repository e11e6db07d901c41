// A PNG writer for fb-sim's top-down picture: 8-bit RGB, no interlace, zlib from the system.
// Not OpenCV's imwrite: libopencv_imgcodecs pulls in ~140 shared libraries (GDAL, codecs) and
// made every fb-sim start 0.12 s slower, a tenth of a whole lockstep FollowBall scenario.
#pragma once
#include <cstdint>
#include <string>

namespace fb::sim {

// rows: height rows of width x 3 bytes in B, G, R order (an OpenCV CV_8UC3 image), row stride
// `stride` bytes. False (and no file left) if it cannot be written.
bool write_png_bgr(const std::string &file, const std::uint8_t *rows, int width, int height,
                   std::size_t stride);

} // namespace fb::sim
