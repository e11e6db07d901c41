// The whole behaviour, every component its own process, in lockstep from fixed scenarios: the
// ball is reached (<= 0.25 m, within ±10° of the heading, FollowBall in STOP), and Turn and
// GoStraight are never active together. Plus the PID on its own.
#include "fb_test_util.hpp"

#include <cmath>
#include <fstream>

#include "../components/followball/pid.hpp"
#include "fb/activation.hpp"

using namespace fb;
using namespace fbtest;

namespace {

struct Outcome {
  bool stopped = false;
  double distance = 0, bearing = 0, t = 0;
  int overlap = 0;
};

Outcome run_scenario(const std::string &body) {
  std::string name = unique_name("fbl");
  std::string scen = "/tmp/" + name + ".scen.toml", launch = "/tmp/" + name + ".toml";
  std::ofstream(scen) << body;
  std::ofstream(launch) << "activate = [\"FollowBall\"]\n[blackboard]\nclock = \"external\"\n"
                        << "[[component]]\nname = \"BallPerception\"\nbinary = \"fb-ballperception\"\n"
                        << "[[component]]\nname = \"Head\"\nbinary = \"fb-head\"\n"
                        << "[[component]]\nname = \"Turn\"\nbinary = \"fb-turn\"\n"
                        << "[[component]]\nname = \"GoStraight\"\nbinary = \"fb-gostraight\"\n"
                        << "[[component]]\nname = \"FollowBall\"\nbinary = \"fb-followball\"\n"
                        << "[[process]]\nname = \"sim\"\nbinary = \"fb-sim\"\nargs = [\"--scenario\", \"" << scen
                        << "\", \"--duration\", \"60\"]\n";
  pid_t l = spawn({bin("fb-launch"), launch, "--name", name});
  Outcome o;
  std::optional<Blackboard> bb;
  // Watch until STOP or the end of the 60 s of sim time. Turn/GoStraight overlap is checked on
  // every change of either state variable.
  eventually([&] {
    if (!bb) {
      auto r = Blackboard::attach(name, "judge");
      if (r) bb.emplace(std::move(*r));
      return false;
    }
    auto t = bb->get("Turn/state"), g = bb->get("GoStraight/state");
    if (t && g && to_string(t->value) == "active" && to_string(g->value) == "active") ++o.overlap;
    auto st = bb->get("FollowBall/state");
    auto time = bb->get("sim/time_s");
    if (time && time->seq) o.t = std::get<double>(time->value);
    if (st && st->seq && to_string(st->value) == "STOP" && o.t > 0.5) {
      o.stopped = true;
      return true;
    }
    return o.t >= 60.0;
  }, std::chrono::milliseconds(120000));
  if (bb) {
    if (auto d = bb->get("sim/ball_distance"); d && d->seq) o.distance = std::get<double>(d->value);
    if (auto b = bb->get("sim/ball_bearing"); b && b->seq) o.bearing = std::get<double>(b->value);
  }
  bb.reset();
  kill(l, SIGTERM);
  wait_exit(l, std::chrono::milliseconds(30000));
  unlink(scen.c_str());
  unlink(launch.c_str());
  return o;
}

} // namespace

class Reaches : public ::testing::TestWithParam<std::pair<const char *, const char *>> {};

TEST_P(Reaches, TheBall) {
  Outcome o = run_scenario(GetParam().second);
  EXPECT_TRUE(o.stopped) << "no STOP within 60 s of sim time (t=" << o.t << ")";
  EXPECT_LE(o.distance, 0.25);
  EXPECT_LE(std::abs(o.bearing), 10 * M_PI / 180);
  EXPECT_EQ(o.overlap, 0) << "Turn and GoStraight active together";
  std::printf("[ scenario %s ] reached in %.1f s: %.3f m, %.1f deg\n", GetParam().first, o.t, o.distance,
              o.bearing * 180 / M_PI);
}

INSTANTIATE_TEST_SUITE_P(
    Scenarios, Reaches,
    ::testing::Values(std::make_pair("ahead", "ball = { x = 1.5, y = 0.0 }\n"),
                      std::make_pair("left", "ball = { x = 1.0, y = 1.2 }\n"),
                      std::make_pair("right", "robot = { theta = 0.3 }\nball = { x = 1.2, y = -1.0 }\n"),
                      std::make_pair("behind", "robot = { theta = 3.0 }\nball = { x = 1.0, y = 0.3 }\n"),
                      std::make_pair("far", "robot = { x = -2.0 }\nball = { x = 1.5, y = 0.5 }\n"),
                      std::make_pair("rolling", "ball = { x = 1.2, y = -0.3, vx = 0.0, vy = 0.25 }\n")),
    [](auto &i) { return std::string(i.param.first); });

TEST(Pid, ProportionalIntegralDerivativeLimitsAndAntiWindup) {
  Pid p({2.0, 0, 0, -1, 1});
  EXPECT_DOUBLE_EQ(p.update(0.25, 0, 0.1), 0.5);
  EXPECT_DOUBLE_EQ(p.update(5.0, 0, 0.1), 1.0) << "output limit";
  Pid i({0, 1.0, 0, -1, 1});
  for (int k = 0; k < 100; ++k) i.update(1.0, 0, 0.1); // saturates after 1 s
  EXPECT_LE(i.integral(), 1.1) << "anti-windup: no growth while saturated";
  EXPECT_LT(i.update(-1.0, 0, 0.1), 1.0) << "comes off the limit at once";
  Pid d({0, 0, 1.0, -10, 10});
  d.update(0, 0, 0.1);
  EXPECT_DOUBLE_EQ(d.update(1.0, 0.5, 0.1), -5.0) << "derivative on the measurement";
  EXPECT_DOUBLE_EQ(d.update(-3.0, 0.5, 0.1), 0.0) << "a setpoint jump does not kick";
}

TEST(FbEval, RunsRandomScenariosAndWritesTheJson) {
  std::string json = "/tmp/" + unique_name("eval") + ".json", png = "/tmp/" + unique_name("eval") + ".png";
  pid_t p = spawn({bin("fb-eval"), "--random", "2", "--seed", "3", "--json", json, "--png", png});
  ASSERT_EQ(exit_code(wait_exit(p, std::chrono::milliseconds(240000))), 0);
  std::ifstream f(json);
  std::string js((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  for (const char *k : {"\"runs\": 2", "\"successes\"", "\"success_rate\"", "\"time_to_ball_s\"", "\"oracle_ratio_p50\"",
                        "\"turn_gostraight_overlap_cycles\": 0", "\"head_limit_violations\": 0", "\"per_run\""})
    EXPECT_NE(js.find(k), std::string::npos) << k << " in " << js;
  EXPECT_EQ(access(png.c_str(), F_OK), 0);
  unlink(json.c_str());
  unlink(png.c_str());
}
