// The remote-broker case over a Wi-Fi-grade link: the simulated robot (fb-sim in real time) on
// blackboard A, the FollowBall tree on the PC's blackboard B, two fb-bridges, and between them
// fb-netem (tests/helpers/netem.cpp) delaying and dropping every datagram in this test's own
// network namespace. The link cases need root (a namespace, iptables, NFQUEUE) and say so when
// skipped; the clean case runs anywhere.
#include <gtest/gtest.h>

#include <cstring>
#include <sched.h>
#include <sys/stat.h>

#include "bridge_util.hpp"
#include "fb/activation.hpp"

using namespace fb;
using namespace fbtest;
using namespace std::chrono_literals;

namespace {

struct LinkCase {
  const char *name;
  double delay_ms, loss;
};
void PrintTo(const LinkCase &c, std::ostream *os) { // in gtest's lines: the link, not its bytes
  *os << c.delay_ms << " ms one way, " << c.loss * 100 << "% lost";
}

// Puts this test process (and every child it starts from now) on an impaired loopback. Empty
// when it is in place; else why it cannot be (the test is then skipped with that reason).
class ImpairedLink {
public:
  std::string start(const LinkCase &c) {
    if (c.delay_ms == 0 && c.loss == 0)
      return "";
    if (unshare(CLONE_NEWNET) != 0)
      return std::string("no private network namespace here (root is needed): ") +
             std::strerror(errno);
    ready_ = "/tmp/" + unique_name("netem") + ".ready";
    log_ = "/tmp/" + unique_name("netem") + ".log";
    int fd = open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    netem_ = Child({bin("fb-netem"), "--in-place", "--delay-ms", std::to_string(c.delay_ms),
                    "--loss", std::to_string(c.loss), "--ready-file", ready_},
                   fd);
    close(fd);
    struct stat st;
    if (!eventually([&] { return stat(ready_.c_str(), &st) == 0 || netem_.wait(1ms) != -1; }))
      return "fb-netem did not start: " + slurp_file(log_);
    if (netem_.pid <= 0)
      return slurp_file(log_); // it ended: its one line says why
    return "";
  }
  std::string log() const { return log_.empty() ? "" : slurp_file(log_); }
  ~ImpairedLink() {
    netem_.stop();
    unlink(ready_.c_str());
    unlink(log_.c_str());
  }

private:
  Child netem_;
  std::string ready_, log_;
};

// The README's remote-broker setup: fb-sim in real time on the robot's blackboard, the robot's
// bridge taking in only the neck and walk commands and the camera switch, the PC's bridge, and the
// PC's tree (launch/followball_pc.toml) registered, not yet active. ready(): the robot's camera
// and joints seen on the PC.
struct RemoteSession {
  Fbd robot, pc;
  Blackboard br = robot.attach("judge"), bp = pc.attach("judge");
  Child sim{{bin("fb-sim"), "-b", robot.name(), "--scenario",
             std::string(FB_SOURCE_DIR) + "/launch/demo_scenario.toml", "--realtime", "--duration",
             "300"}};
  BridgeProc pr{robot.name(),
                {"--mirror", "*", "--allow-write", "Walk/target", "--allow-write", "Head*/velocity",
                 "--allow-write", "Head*/target", "--allow-write", "Head*/speed", "--allow-write",
                 "Camera/active"}};
  BridgeProc pp{pc.name(), {"--mirror", "*", "--allow-write", "*"}};
  Child comps{{bin("fb-launch"), std::string(FB_SOURCE_DIR) + "/launch/followball_pc.toml",
               "--name", pc.name(), "--attach"}};
  bool ready() {
    return eventually([&] { return fb::component(bp, "FollowBall").ok(); }, 20s) &&
           eventually([&] { return bp.find("Camera/image").ok(); }, 20s) &&
           eventually([&] { return !std::isnan(num(bp, "HeadYaw/position")); }, 20s) &&
           eventually([&] { return br.find("sim/stale_stops").ok(); }, 20s);
  }
  std::string logs() const { return "robot: " + pr.log() + "\npc: " + pp.log(); }
};

class RemoteBroker : public ::testing::TestWithParam<LinkCase> {};

} // namespace

// The tree on the PC must walk the robot to the ball and hold STOP there.
TEST_P(RemoteBroker, TheFollowBallTreeOnAPcWalksTheRobotToTheBall) {
  ImpairedLink link;
  if (auto why = link.start(GetParam()); !why.empty())
    GTEST_SKIP() << GetParam().name << ": " << why;
  RemoteSession rs;
  ASSERT_TRUE(rs.ready()) << rs.logs();
  auto &br = rs.br, &bp = rs.bp;
  auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0);
  };
  ASSERT_TRUE(activate(bp, "FollowBall", "test", true));
  // Woken by each state change, at least twice a second: what the robot did, for a failure.
  std::string trace;
  auto state = [&] { return str(bp, "FollowBall/state"); };
  auto note = [&] {
    char line[160];
    std::snprintf(line, sizeof line, "%6.1f s %-12s distance %.2f m bearing %+.0f deg\n",
                  elapsed().count(), state().c_str(), num(br, "sim/ball_distance"),
                  num(br, "sim/ball_bearing") * 180 / M_PI);
    trace += line;
  };
  while (state() != "STOP" && elapsed() < 90s) {
    auto s = bp.get("FollowBall/state");
    (void)bp.wait_for_change("FollowBall/state", s ? s->seq : 0, after(500ms));
    note();
  }
  ASSERT_EQ(state(), "STOP") << trace << rs.logs() << "\nlink: " << link.log();
  RecordProperty("time_to_ball_s", std::to_string(elapsed().count()));
  // STOP holds: the commands still in flight when it was decided do not walk the robot off.
  auto s = bp.get("FollowBall/state");
  EXPECT_FALSE(bp.wait_for_change("FollowBall/state", s->seq, after(3s)).ok())
      << "STOP did not hold: " << state() << "\n"
      << trace;
  // At the ball, as fb-eval judges it: within 0.25 m and 10 degrees, with the camera the tree
  // chose (a switch to the bottom camera that never reached the robot once stopped it short).
  EXPECT_TRUE(eventually([&] { return str(br, "Camera/active") == str(bp, "Camera/active"); }, 5s));
  EXPECT_LE(num(br, "sim/ball_distance"), 0.25) << trace;
  EXPECT_LE(std::abs(num(br, "sim/ball_bearing")), 10 * M_PI / 180) << trace;
  EXPECT_EQ(br.get("Walk/target")->writer, "fb-bridge") << "the walk came from the PC";
  EXPECT_GE(num(br, "Bridge/rejected"), 1) << "what the robot does not allow is refused";
}

// Wi-Fi as the issue measured it (50 ms one way, 5% of datagrams lost) and twice as bad.
INSTANTIATE_TEST_SUITE_P(Link, RemoteBroker,
                         ::testing::Values(LinkCase{"Loopback", 0, 0},
                                           LinkCase{"WiFi50msLoss5", 50, 0.05},
                                           LinkCase{"WiFi100msLoss10", 100, 0.10}),
                         [](const auto &i) { return std::string(i.param.name); });

// The PC (its bridge) killed while the robot walks: the robot stops by itself within fb-sim's
// command timeout (0.5 s), because a command from the network is stamped when it arrived (the
// PC's stamp is on the PC's clock, which says nothing of its age here).
TEST(RemoteBrokerFaults, KillingThePcsBridgeStopsTheRobot) {
  RemoteSession rs;
  ASSERT_TRUE(rs.ready()) << rs.logs();
  auto walking = [&] {
    auto w = rs.br.get("Walk/target");
    auto *v = w && w->seq ? std::get_if<std::vector<double>>(&w->value) : nullptr;
    // Commands keep coming (Turn and GoStraight write every step), and one of them moves it.
    return v && v->size() == 3 && w->seq >= 5 && (std::abs((*v)[0]) + std::abs((*v)[2])) > 0.05;
  };
  ASSERT_TRUE(activate(rs.bp, "FollowBall", "test", true));
  ASSERT_TRUE(eventually(walking, 30s)) << "the PC's tree walks the robot\n" << rs.logs();
  auto stale_stops = [&] { // 0 until the first
    double n = num(rs.br, "sim/stale_stops");
    return std::isnan(n) ? 0.0 : n;
  };
  const double stops = stale_stops();
  rs.pp.stop(SIGKILL);
  EXPECT_TRUE(eventually([&] { return stale_stops() > stops; }, 3s))
      << "the robot walked on after its commander died: " << stale_stops();
}
