// The system: step jitter, activation latency, fb-sim's real-time factor, a whole FollowBall
// scenario, BallPerception on a frame.
#include <CLI/CLI.hpp>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <functional>
#include <linux/futex.h>
#include <optional>
#include <sched.h>
#include <signal.h>
#include <sstream>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <sys/utsname.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

#include <fb/activation.hpp>
#include <fb/blackboard.hpp>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "ball_detector.hpp"
#include "bench.hpp"
#include "fb/nao/camera.hpp"
#include "pingpong.hpp"
#include "render.hpp"
#include "walk/gait.hpp"

namespace fbbench {
using namespace std::chrono_literals;

// --- components: step-period jitter and activation latency -------------------------------------

// Lateness of each periodic wake against its due time: the mechanism every component's step()
// rides on. Measured in a child process pinned to cpu0, optionally with a busy loop on cpu1.
namespace {

// The limit a periodic wake can reach: a clock_nanosleep(TIMER_ABSTIME) loop with the thread's
// timer slack at 1 ns (what the subscription's thread also has), lateness in us.
void nanosleep_lateness(double hz, int ticks, std::vector<double> &late) {
  (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  const std::int64_t period = std::int64_t(1e9 / hz);
  std::int64_t due = (now_ns() / period + 1) * period;
  for (int i = 0; i < ticks; ++i, due += period) {
    timespec ts{time_t(due / 1'000'000'000), long(due % 1'000'000'000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    late.push_back(double(now_ns() - due) / 1000.0);
  }
}

void send_vector(int fd, const std::vector<double> &v) {
  std::size_t n = v.size();
  if (write(fd, &n, sizeof n) != sizeof n)
    _exit(1);
  if (n && write(fd, v.data(), n * sizeof(double)) != ssize_t(n * sizeof(double)))
    _exit(1);
}

std::vector<double> read_vector(int fd) {
  std::size_t n = 0;
  std::vector<double> v;
  if (read(fd, &n, sizeof n) != sizeof n || n >= 1000000)
    return v;
  v.resize(n);
  std::size_t got = 0;
  while (got < n * sizeof(double)) {
    ssize_t r = read(fd, reinterpret_cast<char *>(v.data()) + got, n * sizeof(double) - got);
    if (r <= 0)
      break;
    got += std::size_t(r);
  }
  return v;
}

} // namespace

// A periodic subscription's lateness beside the clock_nanosleep limit, interleaved in five blocks
// on the same thread (this VM's timer figures drift over seconds: only alternation compares).
std::vector<Stats> step_jitter(const std::string &bb_name, double hz, int ticks, bool loaded) {
  pid_t hog = -1;
  if (loaded) {
    hog = fork();
    if (hog == 0) {
      pin(1);
      std::atomic<std::uint64_t> x{0};
      for (;;)
        x.fetch_add(1, std::memory_order_relaxed);
    }
  }
  int fds[2];
  if (pipe(fds) != 0)
    std::exit(1);
  pid_t child = fork();
  if (child == 0) {
    pin(0);
    auto bb = fb::Blackboard::attach(bb_name, "jitter").value();
    std::vector<double> ours, limit;
    const int block = std::max(2, ticks / 5);
    for (int round = 0; round < 5; ++round) {
      auto sub = bb.subscribe_periodic({hz, false}).value();
      for (int i = 0; i < block + 3; ++i) {
        if (!sub.wait(fb::after(5s)).value())
          break;
        double l = double(std::int64_t(bb.now_ns()) - std::int64_t(sub.tick_ns())) / 1000.0;
        if (i >= 3)
          ours.push_back(l);
        sub.ack();
      }
      nanosleep_lateness(hz, block, limit);
    }
    send_vector(fds[1], ours);
    send_vector(fds[1], limit);
    _exit(0);
  }
  std::vector<double> ours = read_vector(fds[0]), limit = read_vector(fds[0]);
  waitpid(child, nullptr, 0);
  close(fds[0]);
  close(fds[1]);
  if (hog > 0) {
    kill(hog, SIGKILL);
    waitpid(hog, nullptr, 0);
  }
  char hzs[16];
  std::snprintf(hzs, sizeof hzs, "%g", hz);
  std::string where = std::string(", subscriber on cpu0, ") +
                      (loaded ? "a busy loop on cpu1" : "machine otherwise idle") +
                      "; five blocks alternating with the limit";
  std::string c = std::string("step_jitter_") + hzs + "hz";
  return {summarize(ours, c, loaded ? "fb-loaded" : "fb", "us",
                    "lateness of each periodic wake after its due time (blackboard wall clock), " +
                        std::to_string(ours.size()) + " ticks" + where),
          summarize(limit, c, loaded ? "limit-nanosleep-loaded" : "limit-nanosleep", "us",
                    "clock_nanosleep(TIMER_ABSTIME) loop, timer slack 1 ns, lateness after each "
                    "due time, " +
                        std::to_string(limit.size()) + " ticks" + where)};
}

// Request -> first step: activate() a component process, timed to the stamp of its first step's
// write (both on the blackboard clock).
Stats activation_latency(const std::string &bin_dir, const std::string &bb_name, int rounds) {
  pid_t comp = fork();
  if (comp == 0) {
    std::string exe = bin_dir + "/fb-stub-component";
    int devnull = open("/dev/null", O_WRONLY);
    dup2(devnull, 2);
    execl(exe.c_str(), exe.c_str(), "-b", bb_name.c_str(), "--name", "Lat", "--hz", "100", nullptr);
    _exit(127);
  }
  auto bb = fb::Blackboard::attach(bb_name, "activator").value();
  std::vector<double> lat;
  for (int i = 0; i < 5000; ++i) {
    auto c = fb::component(bb, "Lat");
    if (c && c->state == fb::ComponentState::inactive)
      break;
    std::this_thread::sleep_for(1ms);
  }
  for (int r = 0; r < rounds; ++r) {
    auto h = bb.find("Lat/out/steps");
    std::uint64_t seq = h ? bb.read(*h)->seq : 0;
    std::uint64_t t0 = bb.now_ns();
    if (!fb::activate(bb, "Lat", "bench", true))
      break;
    if (!bb.wait_for_change("Lat/out/steps", seq, fb::after(5s)))
      break;
    auto s = bb.get("Lat/out/steps").value();
    lat.push_back(double(s.stamp_ns - t0) / 1000.0);
    (void)fb::deactivate(bb, "Lat", "bench", true);
    for (int i = 0; i < 5000; ++i) {
      auto c = fb::component(bb, "Lat");
      if (c && c->state == fb::ComponentState::inactive)
        break;
      std::this_thread::sleep_for(100us);
    }
  }
  kill(comp, SIGTERM);
  waitpid(comp, nullptr, 0);
  return summarize(lat, "activation_latency", "fb", "us",
                   "activate() of a component process at 100 Hz to the stamp of its first step's "
                   "write; " +
                       std::to_string(rounds) + " activations, deactivated in between");
}

// --- fb-sim real-time factor: lockstep, as fast as the machine allows ---------------------------

namespace {

enum class Body { planar, nao_standing, nao_walking };

// One lockstep fb-sim run: its real-time factor as it reports it (0 if it did not).
double one_sim_rtf(const std::string &bin_dir, double secs, bool camera, Body body) {
  FbdProc fbd(bin_dir, {"--clock", "external"});
  std::optional<Proc> motion;
  const bool nao = body != Body::planar;
  if (nao) { // the joint loop closed through the blackboard at LoLA's 83 Hz
    const bool walk = body == Body::nao_walking;
    motion.emplace(
        std::vector<std::string>{bin_dir + (walk ? "/fb-walk" : "/fb-posture"), "-b", fbd.name});
    const std::string ctl = "'" + bin_dir + "/fbctl' -b " + fbd.name;
    if (walk) // ahead and turning: every joint of the legs busy
      (void)std::system((ctl + " set Walk/target '[1, 0, 0.3]' >/dev/null 2>&1").c_str());
    const std::string act = ctl + " activate " + (walk ? "Walk" : "Posture") + " >/dev/null 2>&1";
    for (int i = 0; i < 200 && std::system(act.c_str()) != 0; ++i) // until it has registered
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::string cmd = "'" + bin_dir + "/fb-sim' -b " + fbd.name + " --lockstep --duration " +
                    std::to_string(secs) + (camera ? "" : " --no-camera") +
                    (nao ? " --model nao --command-timeout 3600" : "") + " 2>&1";
  FILE *f = popen(cmd.c_str(), "r");
  char line[512];
  double rtf = 0, wall = 0, sim = 0;
  while (f && std::fgets(line, sizeof line, f))
    if (std::sscanf(line, "fb-sim: %lf s simulated in %lf s (real-time factor %lf", &sim, &wall,
                    &rtf) == 3)
      break;
  if (f)
    pclose(f);
  return rtf;
}

} // namespace

// The planar model and the articulated Nao, with and without the camera, in one run on one
// machine (Simbody's speed differs ~3x between machines of this kind: compare rows, not runs).
std::vector<Stats> sim_rtf(const std::string &bin_dir, double secs) {
  std::vector<Stats> out;
  double planar[2] = {0, 0};
  for (Body body : {Body::planar, Body::nao_standing, Body::nao_walking})
    for (bool camera : {true, false}) {
      const bool nao = body != Body::planar, walking = body == Body::nao_walking;
      const double rtf = one_sim_rtf(bin_dir, secs, camera, body);
      Stats s;
      s.case_name = "sim_rtf";
      s.system = std::string(walking ? "fb-sim-nao-walking"
                             : nao   ? "fb-sim-nao"
                                     : "fb-sim") +
                 (camera ? "-640x480@30" : "-physics");
      s.unit = "x";
      s.p50 = s.p90 = s.p99 = s.max = s.mean = rtf;
      s.n = 1;
      s.method =
          std::to_string(secs) + " s of sim time in lockstep (fbd --clock external), " +
          (camera ? "640x480 BGR frames rendered at 30 fps into Camera/image" : "no camera") +
          "; figure = sim time / wall time of the fb-sim process";
      if (!nao) {
        planar[camera ? 0 : 1] = rtf;
        s.method += "; the planar model (a rigid body on a prescribed walk), no component";
      } else {
        char r[160];
        std::snprintf(r, sizeof r,
                      "; the articulated Nao (--model nao), %s at 83 Hz through the blackboard; "
                      "%.3f of the planar model's figure; aim >= %s",
                      walking ? "fb-walk walking it (Walk/target [1, 0, 0.3])"
                              : "fb-posture holding it",
                      planar[camera ? 0 : 1] > 0 ? rtf / planar[camera ? 0 : 1] : 0.0,
                      walking ? "1x (real time)" : "5x");
        s.method += r;
      }
      out.push_back(s);
    }
  return out;
}

// --- a whole FollowBall scenario: fb-sim and the five components, each its own process ---------

Stats followball_rtf(const std::string &bin_dir, int runs) {
  std::string json = "/tmp/fb_bench_eval_" + std::to_string(getpid()) + ".json";
  std::string cmd = "'" + bin_dir + "/fb-eval' --random " + std::to_string(runs) +
                    " --seed 7 --json " + json + " >/dev/null 2>&1";
  double rtf = NAN;
  if (std::system(cmd.c_str()) == 0) {
    std::ifstream in(json);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    auto at = text.find("\"rtf_p50\": ");
    if (at != std::string::npos)
      rtf = std::strtod(text.c_str() + at + 11, nullptr);
  }
  std::remove(json.c_str());
  Stats s;
  s.case_name = "followball_rtf";
  s.system = "fb-eval";
  s.unit = "x";
  s.p50 = s.p90 = s.p99 = s.max = s.mean = rtf;
  s.n = runs;
  s.method =
      "fb-eval --random " + std::to_string(runs) +
      " --seed 7: fbd, fb-sim (640x480@30 BGR) and the five components as processes in lockstep; "
      "figure = p50 over runs of sim time to STOP / wall time from fb-launch's start";
  return s;
}

// --- BallPerception: ms per 640x480 frame (cvtColor to HSV, threshold, largest blob) ----------

std::vector<Stats> ballperception_frame(int frames) {
  cv::setNumThreads(1); // the aim is per core
  fb::nao::CameraModel cam = fb::nao::CameraModel::v3();
  cv::Mat bgr, hsv;
  fb::sim::render(cam, fb::nao::camera_pose(0, 0, 0, 0, 0.3, false), fb::sim::Field{},
                  Eigen::Vector3d(1.5, 0.2, 0.0325), fb::sim::Look{}, 1, bgr);
  fb::BallDetector det;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  std::vector<Stats> out;
  // BGR (the sim's default), HSV (Camera/colorspace = HSV), and the old whole-frame way.
  cv::Mat h2, mask, lab, st, ce; // the reference's scratch, reused like the detector's
  for (int mode : {0, 1, 2}) {
    std::vector<double> ms;
    for (int i = 0; i < frames + 10; ++i) {
      std::int64_t t0 = now_ns();
      fb::BallSeen r;
      if (mode == 0)
        r = det.detect_bgr(bgr, {});
      else if (mode == 1)
        r = det.detect(hsv, {});
      else {
        cv::cvtColor(bgr, h2, cv::COLOR_BGR2HSV);
        cv::inRange(h2, cv::Scalar(5, 120, 70), cv::Scalar(25, 255, 255), mask);
        r.seen = cv::connectedComponentsWithStats(mask, lab, st, ce, 8, CV_32S) > 1;
      }
      std::int64_t t1 = now_ns();
      if (!r.seen)
        std::exit(6);
      if (i >= 10)
        ms.push_back(double(t1 - t0) / 1e6);
    }
    const char *sys = mode == 0 ? "fb-bgr" : mode == 1 ? "fb-hsv" : "opencv-whole-frame";
    const char *how =
        mode == 0   ? "BGR frame: colour table on a half-resolution grid, labels, full-resolution "
                      "box of the largest blob"
        : mode == 1 ? "HSV frame (Camera/colorspace = HSV): thresholds on the grid, labels, box"
                    : "reference: cvtColor to HSV, inRange and connectedComponentsWithStats on the "
                      "whole frame";
    out.push_back(summarize(
        ms, "ballperception_frame", sys, "ms",
        std::string("BallPerception's per-frame work on a rendered 640x480 frame, one core; ") +
            how + "; " + std::to_string(frames) + " frames after 10 warm-up"));
  }
  return out;
}

// The walking engine's own work per LoLA cycle (the step generator and both legs' inverse
// kinematics), one core, walking at the full forward target with a turn: beside the 12 ms cycle
// it must fit.
std::vector<Stats> walk_cycle(int cycles) {
  fb::walk::Gait gait;
  fb::walk::LegAngles l{0, 0, -0.45, 0.7, -0.35, 0}, r = l;
  std::vector<double> us;
  for (int i = 0; i < cycles + 100; ++i) {
    std::int64_t t0 = now_ns();
    fb::walk::Stance st = gait.step(0.012, {1, 0, 0.3});
    auto ql = fb::walk::solve_leg(fb::walk::Side::left, st.left, l);
    auto qr = ql ? fb::walk::solve_leg(fb::walk::Side::right, st.right, r, ql->q.hip_yaw_pitch)
                 : std::nullopt;
    std::int64_t t1 = now_ns();
    if (!ql || !qr)
      std::exit(6);
    l = ql->q, r = qr->q;
    if (i >= 100)
      us.push_back(double(t1 - t0) / 1e3);
  }
  Stats s =
      summarize(us, "walk_cycle", "fb-walk", "us",
                "the walk's work per 12 ms LoLA cycle (steps, both legs' inverse kinematics), "
                "one core; " +
                    std::to_string(cycles) + " cycles after 100 warm-up; the limit: 12000 us");
  return {s};
}

} // namespace fbbench
