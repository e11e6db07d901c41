// fb-bbdemo: what scripts/demo runs until the simulated FollowBall session exists. Three
// processes on one blackboard: a fake BallPerception writes a ball moving across the image at
// 10 Hz, a Head process reads Head/pan (connected to BallPerception/x) on every change and
// writes a yaw command, and this process prints what the blackboard holds.
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

#include <fb/blackboard.hpp>

using namespace std::chrono_literals;

static int ball_perception(const std::string &name, double secs) {
  auto bb = fb::Blackboard::attach(name, "BallPerception").value();
  auto x = bb.declare("BallPerception/x", fb::Type::float64).value();
  auto y = bb.declare("BallPerception/y", fb::Type::float64).value();
  auto n = bb.declare("BallPerception/n", fb::Type::int64).value();
  auto tick = bb.subscribe_periodic({10.0, false}).value();
  for (int k = 0; k < int(secs * 10); ++k) {
    if (!tick.wait(fb::after(2s)).value())
      break;
    double t = double(bb.now_ns()) / 1e9;
    (void)bb.write(x, std::sin(t));
    (void)bb.write(y, 0.3 * std::cos(t));
    (void)bb.write(n, std::int64_t(400 + 200 * std::sin(t / 2)));
    tick.ack();
  }
  return 0;
}

static int head(const std::string &name) {
  auto bb = fb::Blackboard::attach(name, "Head").value();
  auto pan = bb.declare("Head/pan", fb::Type::float64).value();
  auto cmd = bb.declare("HeadYaw/velocity", fb::Type::float64).value();
  auto sub = bb.subscribe(pan).value();
  for (;;) {
    auto got = sub.wait(fb::after(2s));
    if (!got.ok() || !*got)
      return 0;
    double e = bb.read_as<double>(pan)->value;
    (void)bb.write(cmd, 8.27 * 0.5 * e); // a P controller, the real Head has two PIDs
  }
}

int main(int argc, char **argv) {
  std::string name = argc > 1 ? argv[1] : fb::Blackboard::default_name();
  double secs = argc > 2 ? std::atof(argv[2]) : 6.0;
  auto bb = fb::Blackboard::attach(name, "bbdemo");
  if (!bb) {
    std::fprintf(stderr, "fb-bbdemo: %s\n", bb.message().c_str());
    return 4;
  }
  (void)bb->declare("BallPerception/x", fb::Type::float64);
  (void)bb->declare("Head/pan", fb::Type::float64);
  if (auto st = bb->connect("BallPerception/x", "Head/pan"); !st) {
    std::fprintf(stderr, "fb-bbdemo: %s\n", st.message().c_str());
    return 1;
  }
  pid_t kids[2];
  if ((kids[0] = fork()) == 0)
    _exit(ball_perception(name, secs));
  if ((kids[1] = fork()) == 0)
    _exit(head(name));
  std::printf("connected BallPerception/x -> Head/pan; BallPerception (10 Hz) and Head run as "
              "their own processes\n\n");
  std::printf("%6s  %8s %8s %5s  %8s  %10s  %s\n", "t[s]", "ball.x", "ball.y", "n", "Head/pan",
              "yaw rad/s", "writes");
  auto show = bb->subscribe_periodic({2.0, false}).value();
  for (int k = 0; k < int(secs * 2); ++k) {
    if (!show.wait(fb::after(2s)).value())
      break;
    auto g = [&](const char *v) {
      auto s = bb->get(v);
      return s && s->seq ? s->value : fb::Value{0.0};
    };
    auto num = [&](const fb::Value &v) {
      if (auto *d = std::get_if<double>(&v))
        return *d;
      if (auto *i = std::get_if<std::int64_t>(&v))
        return double(*i);
      return 0.0;
    };
    auto seq = bb->get("BallPerception/x");
    std::printf("%6.1f  %8.3f %8.3f %5.0f  %8.3f  %10.3f  %llu\n", double(bb->now_ns()) / 1e9,
                num(g("BallPerception/x")), num(g("BallPerception/y")), num(g("BallPerception/n")),
                num(g("Head/pan")), num(g("HeadYaw/velocity")),
                seq ? (unsigned long long)seq->seq : 0ull);
    std::fflush(stdout);
    show.ack();
  }
  waitpid(kids[0], nullptr, 0);
  kill(kids[1], SIGTERM);
  waitpid(kids[1], nullptr, 0);
  std::printf("\nblackboard '%s': %u variables in use, %llu process deaths\n", name.c_str(),
              bb->daemon_info().used, (unsigned long long)bb->daemon_info().deaths);
  return 0;
}
