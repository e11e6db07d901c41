#include "video_session.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>
#include <vector>

#include "fb/blackboard.hpp"
#include "fb/nao/frame.hpp"
#include "fb/nao/io.hpp"
#include "fb/privileged.hpp"

namespace fb::nao {

namespace {

using namespace std::chrono_literals;
constexpr auto kStepClockWait = 30s; // a lockstep tick that takes longer is an error

struct Failed {
  int code;
};

// One thread per command variable, woken on every write: a command burst between two frames
// is still recorded write by write (coalesced writes are counted in the `missed` column).
class Recorder {
public:
  Recorder(Blackboard &bb, const std::string &file) : bb_(bb) {
    if (!file.empty()) {
      out_.open(file);
      out_ << "t_ms,variable,value,seq,writer,missed\n";
    }
    count_ = bb.declare("Video/commands", Type::int64).value();
    (void)bb.write(count_, std::int64_t(0)); // a counter; fbd gone: the run ends (4)
  }
  bool ok() const { return !out_.fail(); }
  void watch(Handle h) {
    auto sub = bb_.subscribe(h);
    if (!sub)
      return;
    threads_.emplace_back([this, h, s = std::move(*sub)]() mutable {
      auto first = bb_.read(h);
      std::uint64_t last = first ? first->seq : 0;
      for (;;) {
        bool stopping = stop_.load();
        auto w = s.wait(after(50ms));
        if (!w)
          return;
        auto v = bb_.read(h);
        if (v && v->seq > last) {
          record(*v, s.missed());
          last = v->seq;
        }
        if (stopping)
          return; // one last look after stop: nothing written before it is lost
      }
    });
  }
  void stop() {
    stop_ = true;
    for (auto &t : threads_)
      t.join();
    threads_.clear();
  }
  ~Recorder() { stop(); }

private:
  void record(const Sample &v, std::uint64_t missed) {
    std::lock_guard lk(mu_);
    ++n_;
    (void)bb_.write(count_, n_); // a counter; fbd gone: the run ends (4)
    if (out_.is_open())
      out_ << double(v.stamp_ns) / 1e6 << "," << v.name << ",\"" << to_string(v.value) << "\","
           << v.seq << "," << v.writer << "," << missed << "\n"
           << std::flush;
  }
  Blackboard &bb_;
  std::ofstream out_;
  std::mutex mu_;
  std::int64_t n_ = 0;
  Handle count_;
  std::atomic<bool> stop_{false};
  std::vector<std::thread> threads_;
};

// Named backends, not CAP_ANY: trying every backend drags in GStreamer and libdc1394 (libusb),
// which print noise and leak, for sources they cannot open anyway.
bool open_source(cv::VideoCapture &cap, const std::string &source) {
  bool is_index = !source.empty() && source.find_first_not_of("0123456789") == std::string::npos;
  if (is_index)
    return cap.open(std::stoi(source), cv::CAP_V4L2);
  if (source.rfind("/dev/video", 0) == 0)
    return cap.open(source, cv::CAP_V4L2);
  return cap.open(source, cv::CAP_FFMPEG) || cap.open(source, cv::CAP_OPENCV_MJPEG);
}

class VideoSession {
public:
  VideoSession(const VideoOptions &o, Blackboard &bb, cv::VideoCapture &cap)
      : o_(o), bb_(bb), cap_(cap), fps_(o.fps), lockstep_(o.lockstep) {
    if (bb.clock_mode() == ClockMode::external)
      lockstep_ = true; // someone must drive it
    declare();
  }
  int run(const std::atomic<bool> &stop);

private:
  // A value out. fbd gone is the only way it fails (the types are ours): the run's alive() check
  // ends it with 4.
  template <class T> void put(Handle h, const T &v) { (void)bb_.write(h, v); }
  Handle decl(std::string_view n, Type t) {
    auto h = bb_.declare(n, t);
    if (!h) {
      std::fprintf(stderr, "fb-video: %s\n", h.message().c_str());
      throw Failed{1};
    }
    return *h;
  }
  void declare();
  bool next_frame(cv::Mat &raw);
  int publish(const cv::Mat &raw, std::uint64_t clock0,
              std::chrono::steady_clock::time_point wall0);

  const VideoOptions &o_;
  Blackboard &bb_;
  cv::VideoCapture &cap_;
  double fps_;
  bool lockstep_;
  Handle image_, resolution_, colorspace_, fps_h_, active_, synchro_, frames_h_, done_h_;
  std::int64_t frame_ = 0;
};

void VideoSession::declare() {
  image_ = decl(nao::kCameraImage, Type::blob);
  resolution_ = decl(nao::kCameraResolution, Type::string);
  colorspace_ = decl(nao::kCameraColorspace, Type::string);
  fps_h_ = decl(nao::kCameraFps, Type::int64);
  active_ = decl(nao::kCameraActive, Type::string);
  synchro_ = decl(nao::kMotionSynchro, Type::int64);
  frames_h_ = decl("Video/frames", Type::int64);
  done_h_ = decl("Video/done", Type::boolean);
  put(decl("Video/source", Type::string), o_.source);
  put(decl(nao::kHeadYawPosition, Type::float64), o_.head_yaw);
  put(decl(nao::kHeadPitchPosition, Type::float64), o_.head_pitch);
  put(decl(nao::kWalkOdometry, Type::vector), std::vector<double>{0, 0, 0});
  put(done_h_, false);
  auto preset = [&](Handle h, const Value &v) {
    if (bb_.read(h)->seq == 0)
      put(h, v);
  };
  preset(resolution_, std::string("640x480"));
  preset(colorspace_, std::string("BGR"));
  preset(active_, std::string("top")); // one camera: top and bottom are the same
  double src_fps = cap_.get(cv::CAP_PROP_FPS);
  if (fps_ <= 0 && src_fps > 0 && src_fps <= 240)
    fps_ = src_fps;
  preset(fps_h_, std::int64_t(fps_ > 0 ? std::min(30.0, std::round(fps_)) : 30));
}

bool VideoSession::next_frame(cv::Mat &raw) {
  if (cap_.read(raw) && !raw.empty())
    return true;
  return o_.loop && frame_ > 0 && cap_.set(cv::CAP_PROP_POS_FRAMES, 0) && cap_.read(raw) &&
         !raw.empty();
}

// One frame onto the blackboard (and, in lockstep, the clock to its time); an exit status, or -1
// to go on.
int VideoSession::publish(const cv::Mat &raw_in, std::uint64_t clock0,
                          std::chrono::steady_clock::time_point wall0) {
  double rate =
      fps_ > 0 ? fps_
               : double(std::clamp<std::int64_t>(bb_.read_as<std::int64_t>(fps_h_)->value, 1, 30));
  const double t = double(frame_) / rate;
  int w = 640, h = 480;
  (void)nao::parse_resolution(to_string(bb_.read(resolution_)->value), w, h); // not one: 640x480
  auto loan = bb_.loan(image_, std::size_t(w) * std::size_t(h) * 3);
  if (!loan) {
    std::fprintf(stderr, "fb-video: %s\n", loan.message().c_str());
    return 1;
  }
  // Resized straight into the chunk readers will view.
  cv::Mat m(h, w, CV_8UC3, loan->data().data()), raw = raw_in;
  if (raw.type() == CV_8UC1)
    cv::cvtColor(raw, raw, cv::COLOR_GRAY2BGR);
  if (raw.cols == w && raw.rows == h)
    raw.copyTo(m);
  else
    cv::resize(raw, m, m.size(), 0, 0, cv::INTER_AREA);
  auto lay = nao::to_colorspace(m, to_string(bb_.read(colorspace_)->value));
  std::uint64_t now = lockstep_ ? clock0 + std::uint64_t(std::llround(t * 1e9)) : bb_.now_ns();
  // In lockstep the frame carries the time the clock is about to reach: components due then see
  // it.
  loan->header() = {lay.size, std::uint32_t(w),     std::uint32_t(h), lay.stride, lay.format, 0,
                    now,      std::uint64_t(frame_)};
  (void)bb_.publish(std::move(*loan)); // fbd gone: the alive() check ends the run
  put(synchro_, std::int64_t(std::llround(t * 1000)));
  put(frames_h_, ++frame_);
  if (lockstep_) {
    if (auto st = Privileged::step_clock_to(bb_, now, after(kStepClockWait)); !st) {
      std::fprintf(stderr, "fb-video: %s\n", st.message().c_str());
      return st.code() == Errc::no_daemon ? 4 : 1;
    }
  } else {
    std::this_thread::sleep_until(wall0 +
                                  std::chrono::microseconds(std::int64_t((t + 1 / rate) * 1e6)));
  }
  return -1;
}

int VideoSession::run(const std::atomic<bool> &stop) {
  Recorder rec(bb_, o_.record);
  if (!rec.ok()) {
    std::fprintf(stderr, "fb-video: cannot write --record '%s'\n", o_.record.c_str());
    return 1;
  }
  for (auto [n, t] : {std::pair{nao::kHeadYawVelocity, Type::float64},
                      {nao::kHeadPitchVelocity, Type::float64},
                      {nao::kHeadYawTarget, Type::float64},
                      {nao::kHeadPitchTarget, Type::float64},
                      {nao::kHeadYawSpeed, Type::float64},
                      {nao::kHeadPitchSpeed, Type::float64},
                      {nao::kWalkTarget, Type::vector}})
    rec.watch(decl(n, t));
  const std::uint64_t clock0 = lockstep_ ? bb_.now_ns() : 0;
  auto wall0 = std::chrono::steady_clock::now();
  cv::Mat raw;
  int rc = 0;
  while (!stop && (o_.max_frames == 0 || frame_ < o_.max_frames) && next_frame(raw)) {
    if (auto st = bb_.alive(); !st) {
      std::fprintf(stderr, "fb-video: %s\n", st.message().c_str());
      rc = 4;
      break;
    }
    if (int r = publish(raw, clock0, wall0); r >= 0) {
      rc = r;
      break;
    }
  }
  rec.stop();
  put(done_h_, true);
  double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  std::fprintf(stderr, "fb-video: %lld frames from %s in %.2f s\n", (long long)frame_,
               o_.source.c_str(), wall);
  return rc;
}

} // namespace

int run_video(const VideoOptions &o, const std::atomic<bool> &stop) {
  cv::VideoCapture cap;
  if (!open_source(cap, o.source)) {
    std::fprintf(stderr,
                 "fb-video: cannot open --source '%s': expected a readable video file, /dev/videoN "
                 "or a camera index\n",
                 o.source.c_str());
    return 1;
  }
  auto bb = Blackboard::attach(o.bb_name, "fb-video");
  if (!bb) {
    std::fprintf(stderr, "fb-video: %s\n", bb.message().c_str());
    return 4;
  }
  if (o.lockstep && bb->clock_mode() != ClockMode::external) {
    std::fprintf(
        stderr,
        "fb-video: --lockstep needs a blackboard on an external clock (fbd --clock external)\n");
    return 1;
  }
  try {
    VideoSession s(o, *bb, cap);
    return s.run(stop);
  } catch (const Failed &f) {
    return f.code;
  }
}

} // namespace fb::nao
