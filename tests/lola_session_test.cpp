// The chain a Nao V6 runs, in simulation: fb-sim --model nao --lola SOCK serves LoLA's socket,
// fb-lola is the body's backend, Walk and the FollowBall tree command it; every part its own
// process. It reaches the ball in lockstep and in real time; fb-lola's joints are the simulator's;
// killing fb-lola, Walk or fb-sim mid-walk ends safe; a second MessagePack implementation reads
// fb-sim's packets and commands its joints.
#include "fb_test_util.hpp"

#include <cmath>
#include <fcntl.h>
#include <fstream>
#include <nlohmann/json.hpp>

#include "fb/activation.hpp"
#include "launch_file.hpp"

using namespace fb;
using namespace fbtest;
using namespace std::chrono_literals;

namespace {

std::vector<double> vec(Blackboard &bb, const char *n) {
  auto v = bb.get(n);
  return v && v->seq ? std::get<std::vector<double>>(v->value) : std::vector<double>{};
}
double num(Blackboard &bb, const char *n) {
  auto v = bb.get(n);
  if (!v || !v->seq)
    return NAN;
  if (auto *i = std::get_if<std::int64_t>(&v->value))
    return double(*i);
  return std::get<double>(v->value);
}

// fbd on the simulator's clock, fb-lola on a socket, fb-walk walking at `target`, and fb-sim
// --lola in lockstep for `seconds` (started by sim()).
struct LolaWalk {
  Fbd fbd{{"--clock", "external"}};
  Blackboard bb = fbd.attach("tester");
  std::string sock = "/tmp/" + unique_name("lola") + ".sock";
  std::string log = "/tmp/" + unique_name("lolalog") + ".txt";
  Child walk{{bin("fb-walk"), "-b", fbd.name()}};
  Child lola;
  explicit LolaWalk(std::vector<double> target) {
    start_lola();
    EXPECT_TRUE(eventually([&] { return component(bb, "Walk").ok(); }));
    EXPECT_TRUE(bb.set("Walk/target", Value{std::move(target)}));
    EXPECT_TRUE(activate(bb, "Walk", "tester", true));
  }
  ~LolaWalk() { unlink(log.c_str()); }
  void start_lola() {
    int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    lola = Child({bin("fb-lola"), sock, "-b", fbd.name()}, fd);
    close(fd);
  }
  Child sim(double seconds) {
    return Child({bin("fb-sim"), "-b", fbd.name(), "--model", "nao", "--lockstep", "--no-camera",
                  "--duration", std::to_string(seconds), "--lola", sock, "--command-timeout",
                  "0.5"});
  }
  double time() {
    return bb.get("sim/time_s") && bb.get("sim/time_s")->seq ? num(bb, "sim/time_s") : 0;
  }
  bool until(double t) {
    return eventually([&] { return time() >= t; }, 90s);
  }
  // The torso never touched the ground (ground truth: fb-lola's IMU may be gone).
  bool fell() { return !std::isnan(num(bb, "sim/torso_down")); }
};

// fb-eval's run through LoLA: fbd, fb-judge, Walk, the five, fb-lola, fb-sim --lola; the verdict.
nlohmann::json eval_through_lola(const std::string &scenario) {
  std::string name = unique_name("lolaeval");
  std::string scen = "/tmp/" + name + ".toml", out = "/tmp/" + name + ".json";
  std::ofstream(scen) << scenario;
  auto r = run_capture({bin("fb-eval"), "--scenario", scen, "--lola", "--json", out}, 300s);
  auto j = nlohmann::json::parse(slurp_file(out), nullptr, false);
  unlink(scen.c_str());
  unlink(out.c_str());
  EXPECT_EQ(r.rc, 0) << r.err;
  return j.is_object() && j["per_run"].size() == 1 ? j["per_run"][0] : nlohmann::json{};
}

} // namespace

// The Done-when of [lola], lockstep: the robot's chain reaches the ball (<= 0.25 m, +-10 deg,
// STOP held 2 s) on its legs, no fall.
TEST(LolaChain, ReachesTheBallInLockstep) {
  auto p = eval_through_lola("model = \"nao\"\nball = { x = 1.2, y = 0.5 }\n");
  ASSERT_TRUE(p.is_object());
  EXPECT_TRUE(p["success"].get<bool>()) << p.dump();
  EXPECT_FALSE(p["fell"].get<bool>()) << p.dump();
  EXPECT_GT(p["steps"].get<int>(), 10) << "it walked there";
  std::printf("[ lola ] lockstep: reached in %.1f s of sim time, %d steps\n",
              p["time_s"].get<double>(), p["steps"].get<int>());
}

// The same in real time, as launch/followball_nao_sim.toml (the demo's articulated session)
// launches it, its socket moved to a path of the test's and fb-sim told to end at the STOP held
// 2 s: the ball is reached, no fall.
TEST(LolaChain, ReachesTheBallInRealTime) {
  auto cfg = launch::load_launch(std::string(FB_SOURCE_DIR) + "/launch/followball_nao_sim.toml");
  ASSERT_TRUE(cfg) << cfg.message();
  const std::string name = unique_name("lolart"), sock = "/tmp/" + name + ".lola",
                    file = "/tmp/" + name + ".toml";
  int moved = 0;
  for (auto &p : cfg->procs) {
    for (auto &a : p.args)
      if (a == "/tmp/followball-sim.lola")
        a = sock, ++moved;
    if (p.name == "sim") {
      for (auto &a : p.args) // the demo's outputs stay the demo's
        if (a.find("/followball_demo.") != std::string::npos)
          a = "/tmp/" + name + a.substr(a.rfind('.'));
      p.args.insert(p.args.end(),
                    {"--duration", "70", "--until", "FollowBall/state=STOP", "--hold", "2"});
    }
  }
  ASSERT_EQ(moved, 2) << "fb-sim and fb-lola on one socket";
  std::ofstream(file) << launch::write_launch(*cfg);
  Child run({bin("fb-launch"), file, "--name", name});
  std::optional<Blackboard> bb;
  ASSERT_TRUE(eventually(
      [&] {
        auto a = Blackboard::attach(name, "tester");
        if (a)
          bb.emplace(std::move(*a));
        return bb.has_value();
      },
      30s));
  ASSERT_TRUE(eventually(
      [&] {
        auto d = bb->get("sim/done");
        return (d && d->seq && std::get<bool>(d->value)) || waitpid(run.pid, nullptr, WNOHANG) != 0;
      },
      150s))
      << "the session did not end";
  ASSERT_EQ(waitpid(run.pid, nullptr, WNOHANG), 0) << "fb-launch ended before the session";
  auto st = bb->get("FollowBall/state");
  ASSERT_TRUE(st && st->seq);
  EXPECT_EQ(to_string(st->value), "STOP");
  EXPECT_LE(num(*bb, "sim/ball_distance"), 0.25);
  EXPECT_LE(std::abs(num(*bb, "sim/ball_bearing")), 10 * M_PI / 180);
  EXPECT_TRUE(std::isnan(num(*bb, "sim/torso_down"))) << "no fall";
  EXPECT_GE(num(*bb, "sim/lola_sent"), 1000) << "its joints went through LoLA";
  std::printf("[ lola ] real time: STOP at %.1f s of sim time, %.3f m from the ball\n",
              vec(*bb, "sim/until_at").empty() ? NAN : vec(*bb, "sim/until_at")[0],
              num(*bb, "sim/ball_distance"));
  bb.reset();
  run.stop();
  unlink(file.c_str());
  for (const char *ext : {".png", ".csv"})
    unlink(("/tmp/" + name + ext).c_str());
}

// What fb-lola wrote from a packet is what the simulator measured, to float32's precision, at
// the same cycle (the two counters equal: fb-sim's packets sent, fb-lola's taken).
TEST(LolaChain, FbLolasJointsAreTheSimulatorsToFloatPrecision) {
  LolaWalk s({0.5, 0, 0});
  Child sim = s.sim(4);
  ASSERT_TRUE(s.until(1));
  int compared = 0;
  ASSERT_TRUE(eventually(
      [&] {
        Handle hs[4] = {*s.bb.find("sim/joints"), *s.bb.find("Joints/position"),
                        *s.bb.find("sim/lola_sent"), *s.bb.find("LoLA/cycles")};
        auto r = s.bb.read_many(hs);
        if (!r || std::get<std::int64_t>((*r)[2].value) != std::get<std::int64_t>((*r)[3].value))
          return false; // between a packet's sending and its taking: look again
        auto a = std::get<std::vector<double>>((*r)[0].value),
             b = std::get<std::vector<double>>((*r)[1].value);
        EXPECT_EQ(a.size(), 25u);
        EXPECT_EQ(b.size(), 25u);
        for (std::size_t j = 0; j < std::min(a.size(), b.size()); ++j)
          EXPECT_EQ(float(a[j]), float(b[j])) << "joint " << j;
        return ++compared == 20;
      },
      60s));
  EXPECT_EQ(exit_code(sim.wait(120s)), 0);
}

// kill -9 of fb-lola mid-walk: fb-sim sees its client gone and stands the Nao in the safe
// posture at once; it never falls, goes nowhere, and the clock goes on. A new fb-lola connects
// and is served.
TEST(LolaChain, AKilledFbLolaLeavesTheNaoStandingAndANewOneIsServed) {
  LolaWalk s({0.5, 0, 0});
  Child sim = s.sim(9);
  ASSERT_TRUE(s.until(3));
  s.lola.stop(SIGKILL);
  ASSERT_TRUE(eventually([&] { return num(s.bb, "sim/lola_dropped") >= 1; }, 30s));
  const double t0 = s.time();
  ASSERT_TRUE(s.until(t0 + 1.5)) << "the clock goes on without it";
  auto stood = vec(s.bb, "sim/robot");
  ASSERT_TRUE(s.until(t0 + 3));
  auto later = vec(s.bb, "sim/robot");
  ASSERT_EQ(stood.size(), 3u);
  // Settling from mid-step into the posture (whichever phase the kill fell in) moves the torso
  // a few cm at most; walking on at half speed would be 13 cm in these 1.5 s.
  EXPECT_LT(std::hypot(later[0] - stood[0], later[1] - stood[1]), 0.05)
      << "goes nowhere: from " << stood[0] << "," << stood[1] << " to " << later[0] << ","
      << later[1];
  EXPECT_FALSE(s.fell());
  s.start_lola();
  ASSERT_TRUE(eventually([&] { return num(s.bb, "sim/lola_clients") >= 2; }, 30s))
      << slurp_file(s.log);
  const double sent = num(s.bb, "sim/lola_sent");
  ASSERT_TRUE(eventually([&] { return num(s.bb, "sim/lola_sent") > sent + 10; }, 30s))
      << "the new one is served";
  EXPECT_EQ(exit_code(sim.wait(120s)), 0);
  EXPECT_FALSE(s.fell());
}

// kill -9 of Walk mid-walk: fbd writes the body's safe values at once, fb-lola sends them, the
// Nao stands where it was.
TEST(LolaChain, AKilledWalkLeavesTheNaoStandingWhereItWas) {
  LolaWalk s({0.5, 0, 0});
  Child sim = s.sim(8);
  ASSERT_TRUE(s.until(3));
  s.walk.stop(SIGKILL);
  const double t0 = s.time();
  ASSERT_TRUE(s.until(t0 + 1.5));
  auto stood = vec(s.bb, "sim/robot");
  ASSERT_TRUE(s.until(t0 + 3.5));
  auto later = vec(s.bb, "sim/robot");
  ASSERT_EQ(stood.size(), 3u);
  EXPECT_LT(std::hypot(later[0] - stood[0], later[1] - stood[1]), 0.02) << "goes nowhere";
  EXPECT_FALSE(s.fell());
  EXPECT_EQ(exit_code(sim.wait(120s)), 0);
}

// kill -9 of fb-sim (the robot's LoLA gone): fb-lola reports it, LoLA/connected false, and it
// connects to the next server on the same path (the dead one's socket file replaced).
TEST(LolaChain, AKilledSimulatorIsReportedAndTheNextOneServed) {
  LolaWalk s({0, 0, 0});
  Child sim = s.sim(60);
  ASSERT_TRUE(s.until(0.5));
  sim.stop(SIGKILL);
  ASSERT_TRUE(eventually(
      [&] {
        auto c = s.bb.get("LoLA/connected");
        return c && c->seq && !std::get<bool>(c->value);
      },
      30s))
      << slurp_file(s.log);
  EXPECT_NE(slurp_file(s.log).find("lost LoLA at " + s.sock), std::string::npos)
      << slurp_file(s.log);
  Child again = s.sim(1);
  const pid_t second = again.pid;
  EXPECT_EQ(exit_code(again.wait(120s)), 0);
  // The second simulator served fb-lola its whole second (a kill -9 closes the dead one's sockets
  // in the kernel's order: fb-lola may first reach its listening socket once more, counted too).
  auto sent = s.bb.get("sim/lola_sent");
  ASSERT_TRUE(sent && sent->seq);
  EXPECT_EQ(sent->writer_pid, second);
  EXPECT_GE(std::get<std::int64_t>(sent->value), 80) << slurp_file(s.log);
  EXPECT_GE(num(s.bb, "LoLA/reconnects"), 1) << slurp_file(s.log);
  EXPECT_EQ(waitpid(s.lola.pid, nullptr, WNOHANG), 0) << "fb-lola runs on";
}

// Python's msgpack (python3-msgpack) as fb-sim's LoLA client: the packets' layout, the joint
// order by the standing Nao's signature, and a command of its own executed by the right joint
// (tests/helpers/lola_check.py --client).
TEST(LolaChain, ASecondMessagePackImplementationReadsAndCommandsTheSimulator) {
  Fbd fbd;
  const std::string sock = "/tmp/" + unique_name("pylola") + ".sock";
  Child sim({bin("fb-sim"), "-b", fbd.name(), "--model", "nao", "--realtime", "--no-camera",
             "--duration", "6", "--lola", sock});
  auto r =
      run_capture({"/usr/bin/python3", std::string(FB_SOURCE_DIR) + "/tests/helpers/lola_check.py",
                   "--client", sock},
                  60s);
  EXPECT_EQ(r.rc, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("lola_check.py: ok"), std::string::npos) << r.out;
}
