// What a robot user feels, on the wall clock with fb-sim in real time and the five components as
// processes: the latency from a camera frame's capture to the head command it causes, and the
// time from FollowBall's activation to its STOP at the ball (the demo scenario). Once with every
// process on one blackboard, once as the remote-broker case: fb-sim on the robot's blackboard,
// the components on a PC's, two fb-bridges on loopback between them.
// Latency: a frame's capture stamp (its blob header, robot clock; a bridge keeps the header, not
// the seq) -> BallPerception/ball naming that frame's seq where it runs -> the first
// HeadYaw/velocity write seen on the robot's blackboard after it (each event timed on the robot's
// clock when an observer thread wakes for it).
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <sched.h>
#include <sys/wait.h>
#include <thread>
#include <tuple>
#include <unistd.h>
#include <variant>

#include "bench.hpp"
#include "fb/activation.hpp"

namespace fbbench {

namespace {

using namespace std::chrono_literals;

struct Log {
  std::mutex mu;
  std::map<std::uint64_t, std::uint64_t> capture;                // seq (pc) -> capture_ns
  std::vector<std::pair<std::uint64_t, std::uint64_t>> percepts; // robot time, frame seq
  std::vector<std::uint64_t> head;                               // robot time of each command
};

// Until stop: every write of var on bb_name, handed to f with this thread's attachments (that
// blackboard's, and the robot's for the clock).
void follow(const std::string &bb_name, const std::string &robot, const std::string &var,
            std::atomic<bool> &stop,
            const std::function<void(fb::Blackboard &, fb::Handle, fb::Blackboard &)> &f) {
  auto bb = fb::Blackboard::attach(bb_name, "bench-latency");
  auto rb = fb::Blackboard::attach(robot, "bench-latency");
  if (!bb || !rb)
    return;
  auto h = bb->declare(var, var == "Camera/image"          ? fb::Type::blob
                            : var == "BallPerception/ball" ? fb::Type::vector
                                                           : fb::Type::float64);
  if (!h)
    return;
  auto sub = bb->subscribe(*h, {});
  while (sub && !stop)
    if (sub->wait(fb::after(100ms)).value_or(false))
      f(*bb, *h, *rb);
}

struct Outcome {
  std::vector<double> latency_ms, age_ms, percept_to_head_ms; // the whole; its two parts
  std::optional<double> time_to_ball_s;
};

// Waits (polling: these are other processes starting) until ready() or the limit.
bool ready_within(const std::function<bool()> &ready, std::chrono::seconds limit) {
  auto end = std::chrono::steady_clock::now() + limit;
  while (!ready())
    if (std::chrono::steady_clock::now() > end)
      return false;
    else
      std::this_thread::sleep_for(20ms);
  return true;
}

Outcome followball_run(const std::string &bin_dir, bool remote, std::chrono::seconds limit) {
  FbdProc robot(bin_dir, {}, "_lat_robot");
  std::optional<FbdProc> pc_fbd;
  if (remote)
    pc_fbd.emplace(bin_dir, std::vector<std::string>{}, "_lat_pc");
  const std::string pc = remote ? pc_fbd->name : robot.name;
  const std::string dom = std::to_string(100 + getpid() % 100);
  std::optional<Proc> bridge_robot, bridge_pc;
  if (remote) {
    bridge_robot.emplace(std::vector<std::string>{
        bin_dir + "/fb-bridge", "-b", robot.name, "--loopback", "--domain", dom, "--mirror", "*",
        "--allow-write", "Walk/target", "--allow-write", "Head*/velocity", "--allow-write",
        "Head*/target", "--allow-write", "Head*/speed", "--allow-write", "Camera/active"});
    bridge_pc.emplace(std::vector<std::string>{bin_dir + "/fb-bridge", "-b", pc, "--loopback",
                                               "--domain", dom, "--mirror", "*", "--allow-write",
                                               "*"});
  }
  Log log;
  std::atomic<bool> stop{false};
  std::thread cam([&] {
    follow(pc, robot.name, "Camera/image", stop,
           [&](fb::Blackboard &bb, fb::Handle h, fb::Blackboard &) {
             if (auto v = bb.view(h)) {
               std::lock_guard<std::mutex> g(log.mu);
               log.capture[v->seq()] = v->header().capture_ns;
             }
           });
  });
  std::thread per([&] {
    follow(pc, robot.name, "BallPerception/ball", stop,
           [&](fb::Blackboard &bb, fb::Handle h, fb::Blackboard &rb) {
             auto s = bb.read(h);
             const auto *v = s ? std::get_if<std::vector<double>>(&s->value) : nullptr;
             if (v && v->size() >= 5) {
               std::lock_guard<std::mutex> g(log.mu);
               log.percepts.emplace_back(rb.now_ns(), std::uint64_t((*v)[4]));
             }
           });
  });
  std::thread head([&] {
    follow(robot.name, robot.name, "HeadYaw/velocity", stop,
           [&](fb::Blackboard &, fb::Handle, fb::Blackboard &rb) {
             std::lock_guard<std::mutex> g(log.mu);
             log.head.push_back(rb.now_ns());
           });
  });
  // Remote: the PC's tree as the README runs it (launch/followball_pc.toml, tuned for a link).
  std::string toml = remote ? std::string(FB_SOURCE_DIR) + "/launch/followball_pc.toml"
                            : followball_launch_file("lat", false, /*activate=*/false);
  Proc comps({bin_dir + "/fb-launch", toml, "--name", pc, "--attach"});
  Proc sim({bin_dir + "/fb-sim", "-b", robot.name, "--scenario",
            std::string(FB_SOURCE_DIR) + "/launch/demo_scenario.toml", "--realtime", "--duration",
            "600"});
  Outcome out;
  auto pcb = fb::Blackboard::attach(pc, "bench-latency");
  // The tree registered, and the robot's camera and joints seen where it runs.
  bool up = pcb && ready_within(
                       [&] {
                         return fb::component(*pcb, "FollowBall").ok() &&
                                pcb->find("Camera/image").ok() && pcb->get("HeadYaw/position");
                       },
                       30s);
  if (up && fb::activate(*pcb, "FollowBall", "bench", true)) {
    auto t0 = std::chrono::steady_clock::now();
    auto end = t0 + limit;
    while (std::chrono::steady_clock::now() < end) {
      auto s = pcb->get("FollowBall/state");
      if (s && s->seq && fb::to_string(s->value) == "STOP") {
        out.time_to_ball_s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        break;
      }
      (void)pcb->wait_for_change("FollowBall/state", s ? s->seq : 0, fb::after(200ms));
    }
  }
  stop = true;
  cam.join(), per.join(), head.join();
  if (!remote)
    std::remove(toml.c_str());
  for (auto [t, frame] : log.percepts) {
    auto c = log.capture.find(frame);
    auto next = std::upper_bound(log.head.begin(), log.head.end(), t);
    if (c != log.capture.end() && next != log.head.end()) {
      out.latency_ms.push_back(double(*next - c->second) / 1e6);
      out.age_ms.push_back(double(std::int64_t(t) - std::int64_t(c->second)) / 1e6);
      out.percept_to_head_ms.push_back(double(*next - t) / 1e6);
    }
  }
  return out;
}

// The remote-broker run over an impaired link: in a child process with a network namespace of its
// own, where fb-netem delays and drops every loopback datagram (tests/helpers/netem.cpp). The time
// to the ball, or why there is none (not root; not reached in the limit).
std::variant<double, std::string> impaired_run(const std::string &bin_dir, double delay_ms,
                                               double loss, std::chrono::seconds limit) {
  int fds[2];
  if (pipe(fds) != 0)
    return std::string("no pipe");
  pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    double t = -1;
    std::string ready = "/tmp/fb_bench_netem_" + std::to_string(getpid());
    if (unshare(CLONE_NEWNET) == 0) {
      Proc netem({bin_dir + "/fb-netem", "--in-place", "--delay-ms", std::to_string(delay_ms),
                  "--loss", std::to_string(loss), "--ready-file", ready});
      if (ready_within([&] { return access(ready.c_str(), F_OK) == 0; }, 10s))
        t = followball_run(bin_dir, true, limit).time_to_ball_s.value_or(-2);
      std::remove(ready.c_str());
    }
    (void)!write(fds[1], &t, sizeof t);
    _exit(0);
  }
  close(fds[1]);
  double t = -1;
  bool got = read(fds[0], &t, sizeof t) == sizeof t;
  close(fds[0]);
  waitpid(pid, nullptr, 0);
  if (!got || t == -1)
    return std::string("no private network namespace with fb-netem here (root is needed)");
  if (t < 0)
    return std::string("not at the ball within ") + std::to_string(limit.count()) + " s";
  return t;
}

} // namespace

std::vector<Stats> latency_cases(const std::string &bin_dir, bool quick) {
  std::vector<Stats> rows;
  const std::string how =
      "fb-sim --realtime on the wall clock (launch/demo_scenario.toml, 640x480 BGR at 30 Hz), "
      "the five components as processes at Table I rates";
  const std::string bridges = "; fb-sim on the robot's blackboard, the components on a PC's, two "
                              "fb-bridges --loopback (--mirror '*', JPEG images at 15 Hz)";
  // A quick run: the local case for a few seconds, no time to the ball.
  for (bool remote : quick ? std::vector<bool>{false} : std::vector<bool>{false, true}) {
    auto o = followball_run(bin_dir, remote, quick ? 3s : 90s);
    const std::string sys = remote ? "fb-remote" : "fb";
    rows.push_back(summarize(o.latency_ms, "camera_to_head_command", sys, "ms",
                             how + (remote ? bridges : "") +
                                 ": a frame's capture stamp to the first HeadYaw/velocity write "
                                 "seen on the robot's blackboard after BallPerception's percept "
                                 "of it; " +
                                 std::to_string(o.latency_ms.size()) + " percepts"));
    rows.push_back(summarize(o.age_ms, "camera_to_percept", sys, "ms",
                             "the first part: a frame's capture stamp to its percept seen "
                             "(the frame's age when BallPerception's 10 Hz tick takes it, 0-33 "
                             "ms by the phase of the 30 Hz camera to the tick, plus its step)"));
    rows.push_back(summarize(o.percept_to_head_ms, "percept_to_head_command", sys, "ms",
                             "the second part: the percept seen to the next HeadYaw/velocity "
                             "write seen on the robot's blackboard (Head steps 2 ms after "
                             "BallPerception on the wall clock)"));
    if (o.time_to_ball_s)
      rows.push_back(summarize({*o.time_to_ball_s}, "followball_time_to_ball", sys, "s",
                               how + (remote ? bridges : "") +
                                   ": activate(FollowBall) to its STOP at the ball, one run"));
  }
  // The same remote-broker run over Wi-Fi-grade links (not in a quick run: a minute each).
  for (auto [delay, loss, sys] :
       {std::tuple{50.0, 0.05, "fb-remote-wifi50"}, std::tuple{100.0, 0.10, "fb-remote-wifi100"}}) {
    if (quick)
      break;
    auto r = impaired_run(bin_dir, delay, loss, 90s);
    const std::string link = "; the link between the bridges " + std::to_string(int(delay)) +
                             " ms one way and " + std::to_string(int(loss * 100)) +
                             "% of datagrams lost (fb-netem: NFQUEUE in a private network "
                             "namespace)";
    if (auto *t = std::get_if<double>(&r))
      rows.push_back(summarize({*t}, "followball_time_to_ball", sys, "s",
                               how + bridges + link + ": activate(FollowBall) to STOP, one run"));
    else
      std::fprintf(stderr, "fb-bench: %s skipped: %s\n", sys, std::get<std::string>(r).c_str());
  }
  return rows;
}

} // namespace fbbench
