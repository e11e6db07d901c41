// A recorded YUYV stream as a camera: the file mmapped, one frame given out per 1/fps of the
// monotonic clock, from the start again at its end when looping.
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <thread>
#include <unistd.h>

#include "fb/os.hpp"
#include "source.hpp"

namespace fb::nao::camera {

namespace {

class File final : public Source {
public:
  File(std::string path, int w, int h, bool loop)
      : path_(std::move(path)), w_(w), h_(h), loop_(loop) {}
  ~File() override { stop(); }
  Status start(int, int, int fps) override;
  Result<RawFrame> next(Deadline deadline) override;
  void release() override {}
  void stop() override {
    if (at_ != MAP_FAILED)
      munmap(at_, size_);
    at_ = MAP_FAILED;
  }
  const std::string &name() const override { return path_; }

private:
  std::string path_;
  int w_, h_;
  bool loop_;
  void *at_ = MAP_FAILED;
  std::size_t size_ = 0, frames_ = 0, next_ = 0;
  std::int64_t period_ns_ = 0, due_ns_ = 0;
};

Status File::start(int, int, int fps) {
  const std::size_t frame = std::size_t(w_) * std::size_t(h_) * 2;
  int fd = open(path_.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0)
    return {errno == ENOENT ? Errc::not_found : Errc::system, path_ + ": " + std::strerror(errno)};
  struct stat st {};
  fstat(fd, &st);
  size_ = std::size_t(st.st_size);
  if (!S_ISREG(st.st_mode) || size_ < frame || size_ % frame != 0) {
    close(fd);
    return {Errc::invalid_argument, path_ + ": expected whole " + std::to_string(w_) + "x" +
                                        std::to_string(h_) + " YUYV frames (" +
                                        std::to_string(frame) + " bytes each), got " +
                                        std::to_string(size_) + " bytes"};
  }
  at_ = mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
  close(fd);
  if (at_ == MAP_FAILED)
    return {Errc::system, path_ + ": mmap: " + std::strerror(errno)};
  frames_ = size_ / frame, next_ = 0;
  period_ns_ = 1'000'000'000 / std::max(1, fps);
  due_ns_ = mono_ns();
  return {};
}

Result<RawFrame> File::next(Deadline deadline) {
  if (next_ == frames_) {
    if (!loop_)
      return Error{Errc::not_found, path_ + ": the recording ended"};
    next_ = 0;
  }
  const auto due = std::chrono::steady_clock::time_point(std::chrono::nanoseconds(due_ns_));
  if (due > deadline) {
    std::this_thread::sleep_until(deadline);
    return Error{Errc::timeout, path_ + ": no frame yet"};
  }
  std::this_thread::sleep_until(due); // the camera's rate
  due_ns_ += period_ns_;
  const std::size_t frame = std::size_t(w_) * std::size_t(h_) * 2;
  return RawFrame{static_cast<const std::uint8_t *>(at_) + frame * next_++, w_, h_,
                  std::size_t(w_) * 2, mono_ns()};
}

} // namespace

std::unique_ptr<Source> file_source(const std::string &path, int width, int height, bool loop) {
  return std::make_unique<File>(path, width, height, loop);
}

} // namespace fb::nao::camera
