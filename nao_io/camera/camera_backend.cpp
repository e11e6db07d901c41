#include "camera_backend.hpp"

#include <cstdio>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "fb/blackboard.hpp"
#include "fb/nao/frame.hpp"
#include "fb/nao/io.hpp"
#include "fb/os.hpp"
#include "source.hpp"

namespace fb::nao::camera {

namespace {

using namespace std::chrono_literals;

struct Settings {
  bool bottom = false;
  int width = 640, height = 480, fps = 30;
  std::string colorspace = "BGR";
};

class Camera {
public:
  Camera(Blackboard &bb, const CameraOptions &o) : bb_(bb), o_(o) {}
  int run(const std::atomic<bool> &stop);

private:
  Status declare();
  Settings settings() const;
  std::unique_ptr<Source> make(bool bottom) const;
  void publish(const RawFrame &f, const Settings &s);
  template <class T> void preset(Handle h, const T &v) {
    if (bb_.read(h)->seq == 0)
      (void)bb_.write(h, v); // fbd gone: the loop's alive() check ends the run
  }

  Blackboard &bb_;
  const CameraOptions &o_;
  Handle image_, active_, resolution_, fps_, colorspace_, model_;
  std::uint64_t frames_ = 0;
  cv::Mat scratch_;
};

Status Camera::declare() {
  Status failed;
  auto decl = [&](std::string_view n, Type t) {
    auto h = bb_.declare(n, t);
    if (!h && failed)
      failed = h.status();
    return h.value_or(Handle{});
  };
  image_ = decl(kCameraImage, Type::blob);
  active_ = decl(kCameraActive, Type::string);
  resolution_ = decl(kCameraResolution, Type::string);
  fps_ = decl(kCameraFps, Type::int64);
  colorspace_ = decl(kCameraColorspace, Type::string);
  model_ = decl(kCameraModel, Type::string);
  if (!failed)
    return failed;
  (void)bb_.write(model_, o_.model); // fbd gone: the loop's alive() check ends the run
  preset(active_, std::string("top"));
  preset(resolution_, std::string("640x480"));
  preset(fps_, std::int64_t(30));
  preset(colorspace_, std::string("BGR"));
  return {};
}

Settings Camera::settings() const {
  Settings s;
  if (auto a = bb_.read(active_))
    s.bottom = to_string(a->value) == "bottom";
  if (auto r = bb_.read(resolution_))
    (void)parse_resolution(to_string(r->value), s.width, s.height); // not one: VGA stays
  if (auto f = bb_.read_as<std::int64_t>(fps_))
    s.fps = int(std::clamp<std::int64_t>(f->value, 1, 30));
  if (auto c = bb_.read(colorspace_))
    s.colorspace = to_string(c->value);
  return s;
}

std::unique_ptr<Source> Camera::make(bool bottom) const {
  const std::string &replay = bottom ? o_.replay_bottom : o_.replay_top;
  if (!o_.replay_top.empty() || !o_.replay_bottom.empty())
    return file_source(replay.empty() ? o_.replay_top : replay, o_.replay_width, o_.replay_height,
                       o_.max_frames == 0);
  return v4l2_source(bottom ? o_.bottom : o_.top);
}

// The frame into the chunk readers will view, in the colour space asked: the conversion (or
// YUV422's row copy) writes the shared memory itself.
void Camera::publish(const RawFrame &f, const Settings &s) {
  const int w = s.width, h = s.height;
  auto loan = bb_.loan(image_, std::size_t(w) * std::size_t(h) * 3);
  if (!loan)
    return; // no chunk free (every one still read): this frame is dropped
  auto *px = reinterpret_cast<std::uint8_t *>(loan->data().data());
  cv::Mat yuyv(f.height, f.width, CV_8UC2, const_cast<std::uint8_t *>(f.yuyv), f.stride);
  const bool same = f.width == w && f.height == h;
  FrameLayout lay;
  if (same && s.colorspace == "YUV422") {
    for (int y = 0; y < h; ++y)
      std::memcpy(px + std::size_t(y) * std::size_t(w) * 2, f.yuyv + std::size_t(y) * f.stride,
                  std::size_t(w) * 2);
    lay = {PixelFormat::yuv422, std::uint32_t(w * h * 2), std::uint32_t(w * 2)};
  } else {
    cv::Mat bgr(h, w, CV_8UC3, px);
    if (same) {
      cv::cvtColor(yuyv, bgr, cv::COLOR_YUV2BGR_YUYV);
    } else { // the driver (or the recording) has another size: scaled to the one asked
      cv::cvtColor(yuyv, scratch_, cv::COLOR_YUV2BGR_YUYV);
      cv::resize(scratch_, bgr, bgr.size(), 0, 0, cv::INTER_AREA);
    }
    lay = to_colorspace(bgr, s.colorspace);
  }
  const std::int64_t age = std::max<std::int64_t>(0, mono_ns() - f.capture_mono_ns);
  const std::uint64_t now = bb_.now_ns();
  loan->header() = {lay.size,
                    std::uint32_t(w),
                    std::uint32_t(h),
                    lay.stride,
                    lay.format,
                    0,
                    now - std::min<std::uint64_t>(now, std::uint64_t(age)),
                    frames_++};
  (void)bb_.publish(std::move(*loan)); // fbd gone: the loop's alive() check ends the run
}

int Camera::run(const std::atomic<bool> &stop) {
  if (auto st = declare(); !st) {
    std::fprintf(stderr, "fb-camera: %s\n", st.message().c_str());
    return st.code() == Errc::no_daemon ? 4 : 1;
  }
  std::unique_ptr<Source> src;
  Settings now;
  bool waiting = false;
  while (!stop) {
    if (auto st = bb_.alive(); !st) {
      std::fprintf(stderr, "fb-camera: %s\n", st.message().c_str());
      return 4;
    }
    Settings want = settings();
    if (!src || !(want.bottom == now.bottom && want.width == now.width &&
                  want.height == now.height && want.fps == now.fps)) {
      src = make(want.bottom);
      if (auto st = src->start(want.width, want.height, want.fps); !st) {
        src.reset();
        if (st.code() != Errc::not_found) {
          std::fprintf(stderr, "fb-camera: %s\n", st.message().c_str());
          return 1;
        }
        if (!waiting)
          std::fprintf(stderr, "fb-camera: waiting for %s\n", st.message().c_str());
        waiting = true;
        (void)bb_.wait_gone(after(500ms)); // gone: the next alive() says so
        continue;
      }
      waiting = false;
    }
    now = want;
    auto f = src->next(after(200ms));
    if (!f) {
      if (f.code() == Errc::timeout)
        continue;
      std::fprintf(stderr, "fb-camera: %s\n", f.message().c_str());
      if (o_.max_frames > 0 || f.code() == Errc::not_found)
        return 0;  // a recording played to its end
      src.reset(); // started again at the next turn
      continue;
    }
    publish(*f, now);
    src->release();
    if (o_.max_frames > 0 && long(frames_) >= o_.max_frames)
      return 0;
  }
  return 0;
}

} // namespace

int run_camera(const CameraOptions &o, const std::atomic<bool> &stop) {
  auto bb = Blackboard::attach(o.bb_name, "fb-camera");
  if (!bb) {
    std::fprintf(stderr, "fb-camera: %s\n", bb.message().c_str());
    return 4;
  }
  return Camera(*bb, o).run(stop);
}

} // namespace fb::nao::camera
