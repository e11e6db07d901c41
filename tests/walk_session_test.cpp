// The Walk component on the articulated Nao (fb-sim --model nao, lockstep), every part its own
// process: it walks where Walk/target says without a fall, stands still at zero, and a killed
// Walk leaves the body standing in its safe posture (fbd writes it), never walking on.
#include "fb_test_util.hpp"

#include <array>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <random>

#include "fb/activation.hpp"
#include "fb/nao/joints.hpp"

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
  // The torso upright (IMU/angles: roll within 0.3 rad, pitch within 0.4).
  void expect_upright() {
    auto imu = vec("IMU/angles");
    ASSERT_EQ(imu.size(), 2u);
    EXPECT_LT(std::abs(imu[0]), 0.3) << "upright";
    EXPECT_LT(std::abs(imu[1]), 0.4) << "upright";
  }
  // Blocks until sim time reaches t (the lockstep clock goes on without the test).
  bool until(double t) {
    return eventually([&] { return time() >= t; }, 60s);
  }
  // The weight each foot carries, kg (the FSRs' sum).
  double carried(const char *foot) {
    double kg = 0;
    for (double f : vec(foot))
      kg += f;
    return kg;
  }
  std::vector<std::string> sim(double seconds) {
    return {bin("fb-sim"),       "-b",         fbd.name(),
            "--model",           "nao",        "--lockstep",
            "--no-camera",       "--duration", std::to_string(seconds),
            "--command-timeout", "3600"};
  }
};

} // namespace

namespace {
// The displacement from a to b (sim/robot or Walk/odometry: x, y, theta) in a's frame.
std::array<double, 3> moved(const std::vector<double> &a, const std::vector<double> &b) {
  const double dx = b[0] - a[0], dy = b[1] - a[1], c = std::cos(a[2]), s = std::sin(a[2]);
  return {c * dx + s * dy, -s * dx + c * dy, b[2] - a[2]};
}
} // namespace

// Full ahead, full aside, full turn (each 1 of its axis, Walk's defaults max_vx 0.18 m/s, max_vy
// 0.06 m/s, max_w 1 rad/s): after the start, the ground truth follows the command within 15%
// and so do the legs' odometry the ground truth, no fall, upright.
TEST(Walk, FollowsTheCommandedVelocityWithinFifteenPercentAndCountsItWithTheLegs) {
  const double max[3] = {0.18, 0.06, 1.0};
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<double> target{0, 0, 0};
    target[std::size_t(axis)] = 1;
    WalkSession s(target);
    Child sim(s.sim(8));
    ASSERT_TRUE(s.until(2));
    // The heading, unwrapped, by the robot's own yaw rate (sim/robot's theta is in (-pi, pi]).
    double heading = 0, last = s.vec("sim/robot")[2];
    auto robot0 = s.vec("sim/robot"), odo0 = s.vec("Walk/odometry");
    const double t0 = s.time();
    std::uint64_t seq = 0;
    for (double t = t0; t < 7.9;) {
      auto r = s.bb.wait_for_change("sim/time_s", seq, fb::after(30s));
      ASSERT_TRUE(r) << r.message();
      seq = *r, t = s.time();
      const double th = s.vec("sim/robot")[2];
      heading += std::remainder(th - last, 2 * M_PI), last = th;
    }
    auto robot = s.vec("sim/robot"), odo = s.vec("Walk/odometry");
    const double dt = s.time() - t0;
    ASSERT_EQ(exit_code(sim.wait(120s)), 0);
    auto ground = moved(robot0, robot), legs = moved(odo0, odo);
    ground[2] = heading;
    const double g = ground[std::size_t(axis)] / dt, l = legs[std::size_t(axis)] / dt;
    std::printf("[ walk ] axis %d: asked %.3f, over ground %.3f, by the legs %.3f\n", axis,
                max[axis], g, l);
    EXPECT_NEAR(g, max[axis], 0.15 * max[axis]) << "axis " << axis;
    EXPECT_NEAR(l, g, 0.15 * std::abs(g)) << "axis " << axis;
    EXPECT_FALSE(s.fallen());
    s.expect_upright();
  }
}

// The stress test's short version (scripts/walk-stress runs 30 minutes): a new random target
// every 0.5-3 s of sim time for 30 s, seeded, each axis over its whole range: no fall.
TEST(Walk, RandomTargetsForThirtySecondsWithoutAFall) {
  WalkSession s({0, 0, 0});
  Child sim(s.sim(30));
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> axis(-1, 1), hold(0.5, 3);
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
  s.expect_upright();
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
  auto later = s.vec("sim/robot");
  ASSERT_EQ(at_kill.size(), 3u);
  EXPECT_LT(std::hypot(later[0] - at_kill[0], later[1] - at_kill[1]), 0.05) << "never walks on";
  s.expect_upright();
  auto cmd = s.bb.get("Joints/command");
  ASSERT_TRUE(cmd && cmd->seq);
  EXPECT_NE(cmd->writer, "Walk") << "the safe posture came after it (fbd's)";
  EXPECT_EQ(exit_code(sim.wait(120s)), 0);
}

// Walking at the full target, then zero: within 2 s of sim time it stands, both feet carrying the
// body, and goes nowhere in the second after.
TEST(Walk, AZeroTargetEndsStandingOnBothFeetWithinTwoSeconds) {
  WalkSession s({1, 0, 0.3});
  Child sim(s.sim(7));
  ASSERT_TRUE(s.until(3));
  ASSERT_TRUE(s.bb.set("Walk/target", Value{std::vector<double>{0, 0, 0}}));
  const double t0 = s.time();
  ASSERT_TRUE(s.until(t0 + 2));
  auto at = s.vec("sim/robot");
  ASSERT_TRUE(s.until(t0 + 3));
  auto later = s.vec("sim/robot");
  EXPECT_LT(std::hypot(later[0] - at[0], later[1] - at[1]), 0.01) << "still";
  EXPECT_LT(std::abs(later[2] - at[2]), 0.02) << "still";
  EXPECT_GT(s.carried("FSR/left"), 1.0) << "both feet down";
  EXPECT_GT(s.carried("FSR/right"), 1.0) << "both feet down";
  EXPECT_FALSE(s.fallen());
  EXPECT_EQ(exit_code(sim.wait(120s)), 0);
}

// The README's push figures: walking ahead at half the target, a push of 1 N s on the torso
// (10 N for 0.1 s) from behind or from the side is taken without a fall.
TEST(Walk, APushOfOneNewtonSecondMidStepIsSurvived) {
  for (auto push : {std::vector<double>{10, 0, 0.1}, std::vector<double>{0, 10, 0.1}}) {
    WalkSession s({0.5, 0, 0});
    Child sim(s.sim(6));
    ASSERT_TRUE(s.until(3));
    ASSERT_TRUE(s.bb.set("sim/push", Value{push}));
    EXPECT_EQ(exit_code(sim.wait(120s)), 0);
    EXPECT_FALSE(s.fallen()) << "push " << push[0] << ", " << push[1];
    s.expect_upright();
  }
}

// A push of 3 N s from behind: the fall is seen (Motion/fallen, stamped in sim time) before the
// torso or head touches the ground (sim/torso_down), the joints go soft in the protective
// crouch, and the walk does not step again.
TEST(Walk, AStrongerPushIsAFallSeenBeforeTheImpactThatEndsSoft) {
  WalkSession s({0.5, 0, 0});
  Child sim(s.sim(7));
  ASSERT_TRUE(s.until(3));
  ASSERT_TRUE(s.bb.set("sim/push", Value{std::vector<double>{30, 0, 0.1}}));
  EXPECT_EQ(exit_code(sim.wait(120s)), 0);
  auto fallen = s.bb.get("Motion/fallen");
  ASSERT_TRUE(fallen && fallen->seq && std::get<bool>(fallen->value)) << "the fall is seen";
  auto down = s.bb.get("sim/torso_down");
  ASSERT_TRUE(down && down->seq) << "the torso reached the ground";
  const double seen = double(fallen->stamp_ns) * 1e-9, impact = std::get<double>(down->value);
  std::printf("[ walk ] fall seen at %.3f s, the torso down at %.3f s\n", seen, impact);
  EXPECT_LT(seen, impact - 0.1) << "seen in time to crouch";
  auto stiff = s.vec("Joints/stiffness");
  ASSERT_EQ(stiff.size(), nao::v6::kJoints);
  for (double k : stiff)
    EXPECT_LE(k, 0.1) << "soft";
  auto cmd = s.bb.get("Joints/command");
  ASSERT_TRUE(cmd && cmd->seq);
  EXPECT_EQ(cmd->writer, "Walk");
  auto q = std::get<std::vector<double>>(cmd->value);
  // Still the crouch at the end, 4 s after the push with Walk/target still asking to walk.
  EXPECT_NEAR(q[nao::v6::index(nao::v6::J::LKneePitch)], 1.6, 1e-9) << "the crouch, no steps";
}
