// V4L2 capture with driver buffers (V4L2_MEMORY_MMAP): the driver fills its buffers, which are
// mapped into this process; a frame is read in place and handed back (VIDIOC_QBUF) once the
// backend has copied or converted it into the blackboard's chunk. Untested on hardware here:
// this machine has no V4L2 device (its tests drive the backend through file_source instead).
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>
#include <vector>

#include "source.hpp"

namespace fb::nao::camera {

namespace {

constexpr unsigned kBuffers = 4;

int xioctl(int fd, unsigned long req, void *arg) {
  int r;
  do
    r = ioctl(fd, req, arg);
  while (r < 0 && errno == EINTR);
  return r;
}

class V4l2 final : public Source {
public:
  explicit V4l2(std::string dev) : dev_(std::move(dev)) {}
  ~V4l2() override { stop(); }
  Status start(int width, int height, int fps) override;
  Result<RawFrame> next(Deadline deadline) override;
  void release() override;
  void stop() override;
  const std::string &name() const override { return dev_; }

private:
  Status fail(const std::string &what) {
    Status st{Errc::system, dev_ + ": " + what + ": " + std::strerror(errno)};
    stop();
    return st;
  }
  Status configure(int width, int height, int fps);
  std::string dev_;
  int fd_ = -1;
  struct Buffer {
    void *at = MAP_FAILED;
    std::size_t length = 0;
  };
  std::vector<Buffer> bufs_;
  int width_ = 0, height_ = 0, held_ = -1;
  std::size_t stride_ = 0;
};

Status V4l2::configure(int width, int height, int fps) {
  v4l2_capability cap{};
  if (xioctl(fd_, VIDIOC_QUERYCAP, &cap) < 0 || !(cap.capabilities & V4L2_CAP_VIDEO_CAPTURE) ||
      !(cap.capabilities & V4L2_CAP_STREAMING)) {
    Status st{Errc::invalid_argument, dev_ + " is not a V4L2 capture device that streams"};
    stop();
    return st;
  }
  v4l2_format f{};
  f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  f.fmt.pix.width = std::uint32_t(width);
  f.fmt.pix.height = std::uint32_t(height);
  f.fmt.pix.pixelformat = V4L2_PIX_FMT_YUYV; // the Nao's cameras' (and NaoCam's kYUV422)
  f.fmt.pix.field = V4L2_FIELD_NONE;
  if (xioctl(fd_, VIDIOC_S_FMT, &f) < 0)
    return fail("VIDIOC_S_FMT (YUYV)");
  if (f.fmt.pix.pixelformat != V4L2_PIX_FMT_YUYV) {
    Status st{Errc::invalid_argument, dev_ + " does not deliver YUYV"};
    stop();
    return st;
  }
  width_ = int(f.fmt.pix.width), height_ = int(f.fmt.pix.height);
  stride_ = f.fmt.pix.bytesperline ? f.fmt.pix.bytesperline : std::size_t(width_) * 2;
  v4l2_streamparm p{};
  p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  p.parm.capture.timeperframe = {1, std::uint32_t(fps)};
  (void)xioctl(fd_, VIDIOC_S_PARM, &p); // a driver without frame rates keeps its own
  return {};
}

Status V4l2::start(int width, int height, int fps) {
  fd_ = open(dev_.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) {
    if (errno == ENOENT)
      return {Errc::not_found, dev_ + ": no such device"};
    return fail("open");
  }
  if (auto st = configure(width, height, fps); !st)
    return st;
  v4l2_requestbuffers rb{};
  rb.count = kBuffers;
  rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  rb.memory = V4L2_MEMORY_MMAP;
  if (xioctl(fd_, VIDIOC_REQBUFS, &rb) < 0 || rb.count < 2)
    return fail("VIDIOC_REQBUFS (mmap)");
  bufs_.resize(rb.count);
  for (unsigned i = 0; i < rb.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (xioctl(fd_, VIDIOC_QUERYBUF, &b) < 0)
      return fail("VIDIOC_QUERYBUF");
    bufs_[i].length = b.length;
    bufs_[i].at = mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
    if (bufs_[i].at == MAP_FAILED)
      return fail("mmap");
    if (xioctl(fd_, VIDIOC_QBUF, &b) < 0)
      return fail("VIDIOC_QBUF");
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (xioctl(fd_, VIDIOC_STREAMON, &type) < 0)
    return fail("VIDIOC_STREAMON");
  return {};
}

Result<RawFrame> V4l2::next(Deadline deadline) {
  for (;;) {
    auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                    deadline - std::chrono::steady_clock::now())
                    .count();
    pollfd p{fd_, POLLIN, 0};
    int r = poll(&p, 1, int(std::max<long>(0, left)));
    if (r == 0)
      return Error{Errc::timeout, dev_ + ": no frame"};
    if (r < 0 && errno != EINTR)
      return Error{Errc::system, dev_ + ": poll: " + std::strerror(errno)};
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (xioctl(fd_, VIDIOC_DQBUF, &b) < 0) {
      if (errno == EAGAIN)
        continue;
      return Error{Errc::system, dev_ + ": VIDIOC_DQBUF: " + std::strerror(errno)};
    }
    if (b.index >= bufs_.size() || b.bytesused < stride_ * std::size_t(height_)) {
      (void)xioctl(fd_, VIDIOC_QBUF, &b); // a short frame (a driver's error): the next one
      continue;
    }
    held_ = int(b.index);
    // The driver's timestamp is CLOCK_MONOTONIC (V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC on any
    // current driver), taken when the frame's capture ended.
    return RawFrame{static_cast<const std::uint8_t *>(bufs_[b.index].at), width_, height_, stride_,
                    std::int64_t(b.timestamp.tv_sec) * 1'000'000'000 +
                        std::int64_t(b.timestamp.tv_usec) * 1000};
  }
}

void V4l2::release() {
  if (held_ < 0)
    return;
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  b.index = std::uint32_t(held_);
  (void)xioctl(fd_, VIDIOC_QBUF, &b); // a failure shows as the next DQBUF's
  held_ = -1;
}

void V4l2::stop() {
  if (fd_ < 0)
    return;
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  (void)xioctl(fd_, VIDIOC_STREAMOFF, &type); // closing stops it too
  for (auto &b : bufs_)
    if (b.at != MAP_FAILED)
      munmap(b.at, b.length);
  bufs_.clear();
  close(fd_);
  fd_ = -1, held_ = -1;
}

} // namespace

std::unique_ptr<Source> v4l2_source(const std::string &device) {
  return std::make_unique<V4l2>(device);
}

} // namespace fb::nao::camera
