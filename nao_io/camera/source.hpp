// Where fb-camera's frames come from: a V4L2 capture device (the Nao V6's /dev/video-top and
// /dev/video-bottom: YUYV, driver buffers mmapped into this process) or a recorded stream of raw
// YUYV frames (a file of width x height x 2 byte frames, mmapped too), which goes through the
// same backend code after it: what a machine without a camera can test.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "fb/result.hpp"
#include "fb/subscription.hpp"

namespace fb::nao::camera {

// One captured frame, valid until release(): YUYV (two pixels in four bytes: Y0 Cb Y1 Cr).
struct RawFrame {
  const std::uint8_t *yuyv = nullptr;
  int width = 0, height = 0;
  std::size_t stride = 0;
  std::int64_t capture_mono_ns = 0; // CLOCK_MONOTONIC when its capture ended
};

class Source {
public:
  virtual ~Source() = default;
  // Streaming at (about) this size and rate; a driver may pick the nearest it has, which the
  // frames then say. Errc::not_found: the device is not there (yet).
  virtual Status start(int width, int height, int fps) = 0;
  // The next frame, or Errc::timeout at the deadline; another error ends the stream.
  virtual Result<RawFrame> next(Deadline deadline) = 0;
  virtual void release() = 0; // the frame next() gave back to the driver
  virtual void stop() = 0;
  virtual const std::string &name() const = 0;
};

std::unique_ptr<Source> v4l2_source(const std::string &device);
// A recorded stream: frames of width x height, given out at the rate start() asks, from the
// start again at its end when loop.
std::unique_ptr<Source> file_source(const std::string &path, int width, int height, bool loop);

} // namespace fb::nao::camera
