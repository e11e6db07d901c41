// fb-video: the `video` backend of the nao_io contract. Camera/image comes from a video file,
// /dev/videoN or a camera index (OpenCV VideoCapture), converted to Camera/resolution and
// Camera/colorspace like NaoCam would deliver it; the motion commands components write are
// recorded (CSV), not executed, so perception and behavior run unchanged on real footage.
//   fb-video --source FILE|/dev/videoN|N [-b NAME] [--loop] [--fps F] [--frames N]
//            [--lockstep] [--record CSV] [--head-yaw RAD] [--head-pitch RAD]
// Nothing moves here: HeadYaw/position and HeadPitch/position stay what --head-yaw/--head-pitch
// say (the pose the footage was shot from), Walk/odometry stays 0.
// With a blackboard on an external clock (fbd --clock external) the frames' times drive the
// clock in lockstep: every due component steps on each frame, as fast as the machine allows.
#include <CLI/CLI.hpp>

#include "fb/usage.hpp"

#include <atomic>
#include <chrono>
#include <csignal>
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

using namespace fb;
using namespace std::chrono_literals;

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop = true;
}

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
    (void)bb.write(count_, std::int64_t(0));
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
    (void)bb_.write(count_, n_);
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

} // namespace

int main(int argc, char **argv) {
  CLI::App app{"fb-video: camera frames from a video file or device; motion commands recorded, not "
               "executed"};
  std::string bb_name = Blackboard::default_name(), source, record;
  bool loop = false, lockstep = false;
  double fps = 0, head_yaw = 0, head_pitch = 0;
  long max_frames = 0;
  app.add_option("-b,--blackboard", bb_name, "blackboard name");
  app.add_option("--source", source, "video file, /dev/videoN, or a camera index")->required();
  app.add_flag("--loop", loop, "start the file again at its end");
  app.add_option("--fps", fps, "frame rate to publish at (default: the source's, else Camera/fps)")
      ->check(CLI::Range(0.1, 240.0));
  app.add_option("--frames", max_frames, "stop after this many frames (0: the whole source)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--lockstep", lockstep,
               "drive the blackboard clock with frame time (fbd --clock external)");
  app.add_option("--record", record, "write the motion commands received to this CSV");
  app.add_option("--head-yaw", head_yaw, "HeadYaw/position to report, rad")
      ->check(CLI::Range(nao::kHeadYawMin, nao::kHeadYawMax));
  app.add_option("--head-pitch", head_pitch, "HeadPitch/position to report, rad")
      ->check(CLI::Range(nao::kHeadPitchMin, nao::kHeadPitchMax));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::usage_error(app, e, "fb-video");
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  cv::VideoCapture cap;
  bool is_index = !source.empty() && source.find_first_not_of("0123456789") == std::string::npos;
  // Named backends, not CAP_ANY: trying every backend drags in GStreamer and libdc1394 (libusb),
  // which print noise and leak, for sources they cannot open anyway.
  bool opened = false;
  if (is_index)
    opened = cap.open(std::stoi(source), cv::CAP_V4L2);
  else if (source.rfind("/dev/video", 0) == 0)
    opened = cap.open(source, cv::CAP_V4L2);
  else
    opened = cap.open(source, cv::CAP_FFMPEG) || cap.open(source, cv::CAP_OPENCV_MJPEG);
  if (!opened) {
    std::fprintf(stderr,
                 "fb-video: cannot open --source '%s': expected a readable video file, /dev/videoN "
                 "or a camera index\n",
                 source.c_str());
    return 1;
  }
  auto att = Blackboard::attach(bb_name, "fb-video");
  if (!att) {
    std::fprintf(stderr, "fb-video: %s\n", att.message().c_str());
    return 4;
  }
  Blackboard &bb = *att;
  if (lockstep && bb.clock_mode() != ClockMode::external) {
    std::fprintf(
        stderr,
        "fb-video: --lockstep needs a blackboard on an external clock (fbd --clock external)\n");
    return 1;
  }
  if (bb.clock_mode() == ClockMode::external)
    lockstep = true; // someone must drive it
  auto decl = [&](std::string_view n, Type t) {
    auto h = bb.declare(n, t);
    if (!h) {
      std::fprintf(stderr, "fb-video: %s\n", h.message().c_str());
      std::exit(1);
    }
    return *h;
  };
  Handle image = decl(nao::kCameraImage, Type::blob),
         resolution = decl(nao::kCameraResolution, Type::string),
         colorspace = decl(nao::kCameraColorspace, Type::string),
         fps_h = decl(nao::kCameraFps, Type::int64),
         active = decl(nao::kCameraActive, Type::string),
         synchro = decl(nao::kMotionSynchro, Type::int64),
         frames_h = decl("Video/frames", Type::int64), done_h = decl("Video/done", Type::boolean);
  (void)bb.write(decl("Video/source", Type::string), source);
  (void)bb.write(decl(nao::kHeadYawPosition, Type::float64), head_yaw);
  (void)bb.write(decl(nao::kHeadPitchPosition, Type::float64), head_pitch);
  (void)bb.write(decl(nao::kWalkOdometry, Type::vector), std::vector<double>{0, 0, 0});
  (void)bb.write(done_h, false);
  if (bb.read(resolution)->seq == 0)
    (void)bb.write(resolution, "640x480");
  if (bb.read(colorspace)->seq == 0)
    (void)bb.write(colorspace, "BGR");
  if (bb.read(active)->seq == 0)
    (void)bb.write(active, "top"); // one camera: top and bottom are the same
  double src_fps = cap.get(cv::CAP_PROP_FPS);
  if (fps <= 0 && src_fps > 0 && src_fps <= 240)
    fps = src_fps;
  if (bb.read(fps_h)->seq == 0)
    (void)bb.write(fps_h, std::int64_t(fps > 0 ? std::min(30.0, std::round(fps)) : 30));

  Recorder rec(bb, record);
  if (!rec.ok()) {
    std::fprintf(stderr, "fb-video: cannot write --record '%s'\n", record.c_str());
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

  const std::uint64_t clock0 = lockstep ? bb.now_ns() : 0;
  auto wall0 = std::chrono::steady_clock::now();
  cv::Mat raw;
  std::int64_t frame = 0;
  int rc = 0;
  while (!g_stop && (max_frames == 0 || frame < max_frames)) {
    if (!cap.read(raw) || raw.empty()) {
      if (loop && frame > 0 && cap.set(cv::CAP_PROP_POS_FRAMES, 0) && cap.read(raw) &&
          !raw.empty()) {
      } else {
        break;
      }
    }
    if (auto st = bb.alive(); !st) {
      std::fprintf(stderr, "fb-video: %s\n", st.message().c_str());
      rc = 4;
      break;
    }
    double rate =
        fps > 0 ? fps
                : double(std::clamp<std::int64_t>(bb.read_as<std::int64_t>(fps_h)->value, 1, 30));
    const double t = double(frame) / rate;
    int w = 640, h = 480;
    (void)nao::parse_resolution(to_string(bb.read(resolution)->value), w, h);
    auto loan = bb.loan(image, std::size_t(w) * std::size_t(h) * 3);
    if (!loan) {
      std::fprintf(stderr, "fb-video: %s\n", loan.message().c_str());
      rc = 1;
      break;
    }
    // Resized straight into the chunk readers will view.
    cv::Mat m(h, w, CV_8UC3, loan->data().data());
    if (raw.type() == CV_8UC1)
      cv::cvtColor(raw, raw, cv::COLOR_GRAY2BGR);
    if (raw.cols == w && raw.rows == h)
      raw.copyTo(m);
    else
      cv::resize(raw, m, m.size(), 0, 0, cv::INTER_AREA);
    auto lay = nao::to_colorspace(m, to_string(bb.read(colorspace)->value));
    std::uint64_t now = lockstep ? clock0 + std::uint64_t(std::llround(t * 1e9)) : bb.now_ns();
    // In lockstep the frame carries the time the clock is about to reach: components due then see
    // it.
    loan->header() = {lay.size, std::uint32_t(w),    std::uint32_t(h), lay.stride, lay.format, 0,
                      now,      std::uint64_t(frame)};
    (void)bb.publish(std::move(*loan));
    (void)bb.write(synchro, std::int64_t(std::llround(t * 1000)));
    (void)bb.write(frames_h, ++frame);
    if (lockstep) {
      auto st = bb.step_clock_to(now, after(30s));
      if (!st) {
        std::fprintf(stderr, "fb-video: %s\n", st.message().c_str());
        rc = st.code() == Errc::no_daemon ? 4 : 1;
        break;
      }
    } else {
      std::this_thread::sleep_until(wall0 +
                                    std::chrono::microseconds(std::int64_t((t + 1 / rate) * 1e6)));
    }
  }
  rec.stop();
  (void)bb.write(done_h, true);
  double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  std::fprintf(stderr, "fb-video: %lld frames from %s in %.2f s\n", (long long)frame,
               source.c_str(), wall);
  return rc;
}
