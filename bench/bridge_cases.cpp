// fb-bridge over Cyclone DDS on loopback: a round trip through two bridges, updates per second,
// a 30 Hz image stream.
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

#include "bench.hpp"
#include "fb/nao/camera.hpp"
#include "pingpong.hpp"
#include "render.hpp"

namespace fbbench {
using namespace std::chrono_literals;

namespace {

std::vector<std::string> with(std::vector<std::string> argv, const std::string &team,
                              const char *member) {
  if (!team.empty())
    argv.insert(argv.end(), {"--security", team + "/" + member});
  return argv;
}

// Two blackboards, each with its fb-bridge, mirroring PP/* (and Camera/* from A to B); with a
// team (scripts/dds-security), both bridges authenticated, access-controlled and encrypted.
struct Pair {
  FbdProc a, b;
  std::string dom = std::to_string(100 + getpid() % 100);
  Proc ba, bb;
  fb::Blackboard A;
  fb::Handle ping, pong;
  std::int64_t k = 1; // the next value written to PP/ping
  explicit Pair(const std::string &bin_dir, const std::string &team = "")
      : a(bin_dir, {}, "_a"), b(bin_dir, {}, "_b"),
        ba(with({bin_dir + "/fb-bridge", "-b", a.name, "--loopback", "--domain", dom, "--mirror",
                 "PP/*", "--allow-write", "PP/pong", "--publish", "Camera/*", "--image", "jpeg"},
                team, "robot")),
        bb(with({bin_dir + "/fb-bridge", "-b", b.name, "--loopback", "--domain", dom, "--mirror",
                 "PP/*", "--allow-write", "PP/ping", "--subscribe", "Camera/*", "--allow-write",
                 "Camera/*"},
                team, "pc")),
        A(fb::Blackboard::attach(a.name, "bench-ping").value()),
        ping(A.declare("PP/ping", fb::Type::int64).value()),
        pong(A.declare("PP/pong", fb::Type::int64).value()) {}
};

// The round trip A -> B -> A; false if the bridges never connected.
bool pingpong(Pair &p, int rounds, std::vector<Stats> &out, const char *system = "fb-bridge-x2",
              const char *how = "") {
  auto &A = p.A;
  auto &ping = p.ping, &pong = p.pong;
  auto &b = p.b;
  std::int64_t &k = p.k;
  // The echo on B: every PP/ping it sees goes back as PP/pong.
  pid_t echo = fork();
  if (echo == 0) {
    pin(1); // as the raw Cyclone ping-pong: pinger on cpu0, echo on cpu1
    auto B = fb::Blackboard::attach(b.name, "bench-echo").value();
    auto bp = B.declare("PP/ping", fb::Type::int64).value(),
         bq = B.declare("PP/pong", fb::Type::int64).value();
    auto sub = B.subscribe(bp).value();
    for (;;) {
      auto w = sub.wait(fb::after(std::chrono::seconds(5)));
      if (!w || !*w)
        _exit(0);
      (void)B.write(bq, B.read_as<std::int64_t>(bp)->value);
    }
  }
  auto sub = A.subscribe(pong).value();
  pin(0);
  auto round = [&](std::int64_t k, std::chrono::milliseconds limit) {
    (void)A.write(ping, k);
    auto end = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < end) {
      auto w = sub.wait(std::min(end, fb::after(limit)));
      if (!w)
        return false;
      if (A.read_as<std::int64_t>(pong)->value == k)
        return true;
    }
    return false;
  };
  // Discovery and matching: until a round gets through.
  bool up = false;
  for (int i = 0; i < 300 && !up; ++i)
    up = round(k++, std::chrono::milliseconds(100));
  if (!up) {
    std::fprintf(stderr, "fb-bench: the bridges did not connect\n");
    kill(echo, SIGKILL);
    waitpid(echo, nullptr, 0);
    return false;
  }
  std::vector<double> rtt;
  int lost = 0;
  for (int i = 0; i < rounds + 200; ++i) {
    auto t0 = now_ns();
    bool ok =
        round(k++, std::chrono::milliseconds(200)); // a lost best-effort sample: the next round
    if (!ok) {
      ++lost;
      continue;
    }
    if (i >= 200)
      rtt.push_back(double(now_ns() - t0) / 1000.0);
  }
  out.push_back(summarize(
      rtt, "pingpong_8B", system, "us",
      "round trip A -> bridge -> DDS -> bridge -> B -> bridge -> DDS -> bridge -> A: an int64 "
      "written on blackboard A, echoed by a process on blackboard B; fb-bridge --mirror on "
      "both, Cyclone DDS 0.10 loopback, best-effort stream topic" +
          std::string(how) + "; " + std::to_string(lost) + " rounds lost and retried"));
  kill(echo, SIGKILL);
  waitpid(echo, nullptr, 0);
  return true;
}

// Updates per second: A offers writes evenly spaced (a sleep per write, so the writer leaves the
// 2 cores to the bridges); what B takes in (best-effort keep-last-1 coalesces the rest).
void updates(Pair &p, bool quick, std::vector<Stats> &out) {
  auto &A = p.A;
  auto &ping = p.ping;
  auto &b = p.b;
  std::int64_t k = p.k;
  auto B = fb::Blackboard::attach(b.name, "bench-count").value();
  auto recv_h = B.find("Bridge/received").value();
  // Evenly spaced means each sleep ends on time: with the default 50 us timer slack a 50 us
  // period would be offered as bursts of writes (which coalesce) after late wake-ups.
  const int slack = prctl(PR_GET_TIMERSLACK, 0UL, 0UL, 0UL, 0UL);
  (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  for (int per_ms : {1, 5, 20}) {
    auto recv0 = B.read_as<std::int64_t>(recv_h)->value;
    auto t0 = now_ns();
    std::int64_t n = 0;
    const std::int64_t dur = quick ? 300'000'000 : 2'000'000'000;
    const std::int64_t period = 1'000'000 / per_ms;
    while (now_ns() - t0 < dur) {
      (void)A.write(ping, k + n++);
      std::this_thread::sleep_until(
          std::chrono::steady_clock::time_point(std::chrono::nanoseconds(t0 + n * period)));
    }
    double secs = double(now_ns() - t0) / 1e9;
    std::this_thread::sleep_for(std::chrono::milliseconds(200)); // the tail in flight
    auto recv1 = B.read_as<std::int64_t>(recv_h)->value;
    Stats s;
    s.case_name = "bridge_updates_" + std::to_string(per_ms * 1000);
    s.system = "fb-bridge";
    s.unit = "x";
    s.p50 = s.p90 = s.p99 = s.max = s.mean = double(recv1 - recv0) / secs;
    s.n = std::size_t(n);
    s.method = "updates per second taken in on B while A offers " + std::to_string(per_ms * 1000) +
               " writes/s of one int64, evenly spaced (" + std::to_string(n) +
               " writes); best-effort keep-last-1: what is not carried is coalesced, the latest "
               "always arrives";
    out.push_back(s);
  }
  if (slack > 0)
    (void)prctl(PR_SET_TIMERSLACK, static_cast<unsigned long>(slack), 0UL, 0UL, 0UL);
}

// A 640x480 BGR stream at 30 Hz for 3 s, JPEG: frames that arrive and the bridges' CPU.
void image(Pair &p, bool quick, std::vector<Stats> &out) {
  auto &A = p.A;
  auto &b = p.b;
  auto &ba = p.ba;
  auto &bb = p.bb;
  auto img = A.declare("Camera/image", fb::Type::blob).value();
  auto B = fb::Blackboard::attach(b.name, "bench-img").value();
  cv::Mat frame(480, 640, CV_8UC3);
  fb::nao::CameraModel cam = fb::nao::CameraModel::v3();
  fb::sim::render(cam, fb::nao::camera_pose(0, 0, 0, 0, 0.3, false), fb::sim::Field{},
                  Eigen::Vector3d(2, 0.3, 0.0325), fb::sim::Look{}, 1, frame);
  double c0 = ba.cpu_s() + bb.cpu_s();
  const int frames = quick ? 15 : 90;
  auto t0 = now_ns();
  for (int i = 0; i < frames; ++i) {
    auto loan = A.loan(img, 640 * 480 * 3).value();
    std::memcpy(loan.data().data(), frame.data, 640 * 480 * 3);
    loan.header() = {640 * 480 * 3,         640, 480,        640 * 3,
                     fb::PixelFormat::bgr8, 0,   A.now_ns(), std::uint64_t(1000 + i)};
    (void)A.publish(std::move(loan));
    std::this_thread::sleep_until(std::chrono::steady_clock::time_point(
        std::chrono::nanoseconds(t0 + (i + 1) * 33'333'333LL)));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  double wall = double(now_ns() - t0) / 1e9, cpu = ba.cpu_s() + bb.cpu_s() - c0;
  std::uint64_t last = 0;
  if (auto h = B.find("Camera/image"))
    if (auto v = B.view(*h))
      last = v->header().frame;
  Stats s;
  s.case_name = "bridge_image_30hz";
  s.system = "fb-bridge-jpeg";
  s.unit = "x";
  s.p50 = s.p90 = s.p99 = s.max = s.mean = 100 * cpu / wall;
  s.n = std::size_t(frames);
  s.method = "640x480 BGR frames published at 30 Hz on A for " + std::to_string(frames / 30) +
             " s, JPEG q80 across two bridges (default --image-hz 15 caps it); figure = % of one "
             "core used by both "
             "bridge processes together; last frame seen on B: " +
             std::to_string(last) + " of " + std::to_string(1000 + frames - 1);
  out.push_back(s);
}

} // namespace

std::vector<Stats> bridge_cases(const std::string &bin_dir, int rounds, bool quick) {
  std::vector<Stats> out;
  {
    Pair p(bin_dir);
    if (pingpong(p, rounds, out)) {
      updates(p, quick, out);
      image(p, quick, out);
    }
  }
  // The same round trip with DDS Security on (a team from scripts/dds-security): its cost.
  const std::string team = "/tmp/fb_bench_team_" + std::to_string(getpid());
  if (!quick && run_out(std::string(FB_SOURCE_DIR) + "/scripts/dds-security " + team +
                        " robot pc > /dev/null 2>&1 && echo ok")
                        .find("ok") != std::string::npos) {
    Pair p(bin_dir, team);
    pingpong(p, rounds, out, "fb-bridge-x2-secure",
             ", DDS Security on (scripts/dds-security: authentication, access control, every "
             "sample encrypted AES-GCM, metadata signed)");
  }
  (void)!std::system(("rm -rf " + team).c_str());
  cpu_set_t all;
  CPU_ZERO(&all);
  for (int c = 0; c < int(sysconf(_SC_NPROCESSORS_ONLN)); ++c)
    CPU_SET(c, &all);
  sched_setaffinity(0, sizeof all, &all); // unpinned again for the cases after this one
  return out;
}

} // namespace fbbench
