// The Walk component on the articulated Nao (fb-sim --model nao, lockstep), every part its own
// process: it walks where Walk/target says without a fall, stands still at zero, and a killed
// Walk leaves the body standing in its safe posture (fbd writes it), never walking on.
#include "fb_test_util.hpp"

#include <cmath>
#include <csignal>
#include <cstdio>
#include <random>

#include "fb/activation.hpp"

using namespace fb;
using namespace fbtest;
using namespace std::chrono_literals;

namespace {

struct WalkSession {
  Fbd fbd{{"--clock", "external"}};
  Blackboard bb = fbd.attach("tester");
  Child walk{{bin("fb-walk"), "-b", fbd.name()}};
  explicit WalkSession(std::vector<double> target) {
    EXPECT_TRUE(eventually([&] { return component(bb, "Walk").ok(); }));
    EXPECT_TRUE(bb.set("Walk/target", Value{std::move(target)}));
    EXPECT_TRUE(activate(bb, "Walk", "tester", true));
  }
  std::vector<double> vec(const char *n) {
    auto v = bb.get(n);
    return v && v->seq ? std::get<std::vector<double>>(v->value) : std::vector<double>{};
  }
  double time() { // sim time, s (0 before the simulator's first step)
    auto v = bb.get("sim/time_s");
    return v && v->seq ? std::get<double>(v->value) : 0.0;
  }
  bool fallen() {
    auto v = bb.get("Motion/fallen");
    return v && v->seq && std::get<bool>(v->value);
  }
  std::vector<std::string> sim(double seconds) {
    return {bin("fb-sim"),       "-b",         fbd.name(),
            "--model",           "nao",        "--lockstep",
            "--no-camera",       "--duration", std::to_string(seconds),
            "--command-timeout", "3600"};
  }
};

} // namespace

// At the full forward target (0.25 m/s asked): after the start, at least 0.15 m/s over ground
// (the planar model's top speed, which the behaviour was tuned to), no fall, upright, and the
// legs' odometry within 25% of the ground truth (the soles slip a little).
TEST(Walk, WalksAheadAtFullTargetWithoutAFallAndCountsItWithTheLegs) {
  WalkSession s({1, 0, 0});
  Child sim(s.sim(10));
  ASSERT_TRUE(eventually([&] { return s.time() >= 2; }, 60s));
  auto robot0 = s.vec("sim/robot"), odo0 = s.vec("Walk/odometry");
  double t0 = s.time();
  ASSERT_EQ(exit_code(sim.wait(120s)), 0);
  auto robot = s.vec("sim/robot"), odo = s.vec("Walk/odometry"), imu = s.vec("IMU/angles");
  ASSERT_EQ(robot.size(), 3u);
  ASSERT_EQ(odo.size(), 3u) << "Walk/odometry written";
  EXPECT_FALSE(s.fallen());
  const double ground = std::hypot(robot[0] - robot0[0], robot[1] - robot0[1]),
               legs = std::hypot(odo[0] - odo0[0], odo[1] - odo0[1]), dt = s.time() - t0;
  std::printf("[ walk ] %.3f m/s over ground, %.3f m/s by the legs, heading %.3f rad\n",
              ground / dt, legs / dt, robot[2]);
  EXPECT_GE(ground / dt, 0.15);
  EXPECT_NEAR(legs / ground, 1.0, 0.25);
  EXPECT_LT(std::abs(robot[2]), 0.3) << "held its heading";
  ASSERT_EQ(imu.size(), 2u);
  EXPECT_LT(std::abs(imu[0]), 0.3) << "upright";
  EXPECT_LT(std::abs(imu[1]), 0.4) << "upright";
}

// The stress test's short version: a new random target every 0.5-3 s of sim time for 30 s,
// seeded, each axis within +-0.6 of its maximum: no fall. (Over the whole range the walk falls
// within about 20 s still: [walk] goes on.)
TEST(Walk, RandomTargetsForThirtySecondsWithoutAFall) {
  WalkSession s({0, 0, 0});
  Child sim(s.sim(30));
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> axis(-0.6, 0.6), hold(0.5, 3);
  double next = 0;
  std::uint64_t seq = 0;
  ASSERT_TRUE(eventually([&] { return s.bb.find("sim/time_s").ok(); }, 60s));
  for (;;) { // each change of sim time, until the session ends
    auto r = s.bb.wait_for_change("sim/time_s", seq, fb::after(30s));
    ASSERT_TRUE(r) << "the clock stopped: " << r.message();
    seq = *r;
    const double t = std::get<double>(s.bb.get("sim/time_s")->value);
    if (t >= 29.9)
      break;
    if (t >= next) {
      std::vector<double> target{axis(rng), axis(rng), axis(rng)};
      ASSERT_TRUE(s.bb.set("Walk/target", Value{target}));
      next = t + hold(rng);
    }
  }
  ASSERT_EQ(exit_code(sim.wait(120s)), 0);
  EXPECT_FALSE(s.fallen());
  auto imu = s.vec("IMU/angles");
  ASSERT_EQ(imu.size(), 2u);
  EXPECT_LT(std::abs(imu[0]), 0.3) << "upright";
  EXPECT_LT(std::abs(imu[1]), 0.4) << "upright";
}

TEST(Walk, AtZeroItStandsStill) {
  WalkSession s({0, 0, 0});
  auto r = run_capture(s.sim(3), 120s);
  ASSERT_EQ(r.rc, 0) << r.err;
  auto robot = s.vec("sim/robot");
  ASSERT_EQ(robot.size(), 3u);
  EXPECT_FALSE(s.fallen());
  EXPECT_LT(std::hypot(robot[0], robot[1]), 0.01) << "stood where it was";
}

// kill -9 of Walk mid-walk: fbd writes the body's safe values (the standing posture at full
// stiffness, fb/nao/actuators.hpp) at once; the torso stays up and goes nowhere.
TEST(Walk, AKilledWalkLeavesTheBodyStandingWhereItWas) {
  WalkSession s({0.5, 0, 0});
  Child sim(s.sim(8));
  ASSERT_TRUE(eventually([&] { return s.time() > 3; }, 60s));
  s.walk.stop(SIGKILL);
  auto at_kill = s.vec("sim/robot");
  ASSERT_TRUE(eventually([&] { return s.time() > 7.5; }, 60s)) << "the clock goes on without it";
  auto later = s.vec("sim/robot"), imu = s.vec("IMU/angles");
  ASSERT_EQ(at_kill.size(), 3u);
  EXPECT_LT(std::hypot(later[0] - at_kill[0], later[1] - at_kill[1]), 0.05) << "never walks on";
  EXPECT_LT(std::abs(imu[0]), 0.3) << "still up";
  EXPECT_LT(std::abs(imu[1]), 0.4) << "still up";
  auto cmd = s.bb.get("Joints/command");
  ASSERT_TRUE(cmd && cmd->seq);
  EXPECT_NE(cmd->writer, "Walk") << "the safe posture came after it (fbd's)";
  EXPECT_EQ(exit_code(sim.wait(120s)), 0);
}
