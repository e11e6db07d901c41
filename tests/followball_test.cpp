// The whole behaviour, every component its own process, in lockstep from fixed scenarios (run by
// fb-eval): the ball is reached (<= 0.25 m, within ±10° of the heading, FollowBall in STOP), and
// Turn and GoStraight are never active together in any 10 ms tick. Plus the PID on its own.
#include "fb_test_util.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sys/stat.h>

#include "fb/activation.hpp"
#include "fb/nao/io.hpp"
#include "fb/step_order.hpp"
#include "launch_file.hpp"
#include "launch_util.hpp"
#include "pid.hpp"

using namespace fb;
using namespace fbtest;

namespace {

struct Outcome {
  bool stopped = false;
  double distance = 0, bearing = 0, t = 0;
  std::int64_t overlap = 0;
  std::string error;
};

// fb-eval runs the scenario (fb-launch: fbd, the five components, fb-sim in lockstep) and judges
// it; fb-sim counts Turn/GoStraight overlap on every 10 ms tick.
Outcome run_scenario(const std::string &body) {
  std::string name = unique_name("fbl");
  std::string scen = "/tmp/" + name + ".scen.toml", out = "/tmp/" + name + ".json";
  std::ofstream(scen) << body;
  auto r = run_capture({bin("fb-eval"), "--scenario", scen, "--json", out},
                       std::chrono::milliseconds(240000));
  Outcome o;
  auto j = nlohmann::json::parse(slurp_file(out), nullptr, false);
  if (r.rc != 0 || !j.is_object() || j["per_run"].size() != 1) {
    o.error = "fb-eval failed (rc " + std::to_string(r.rc) + "): " + r.err;
  } else {
    auto &p = j["per_run"][0];
    o.stopped = p["stopped"].get<bool>();
    o.t = p["time_s"].is_number() ? p["time_s"].get<double>() : 0;
    o.distance = p["distance_m"].is_number() ? p["distance_m"].get<double>() : 1e9;
    o.bearing = p["bearing_deg"].is_number() ? p["bearing_deg"].get<double>() * M_PI / 180 : 1e9;
    o.overlap = p["overlap_cycles"].get<std::int64_t>();
    o.error = p["error"].get<std::string>();
  }
  unlink(scen.c_str());
  unlink(out.c_str());
  return o;
}

} // namespace

class Reaches : public ::testing::TestWithParam<std::pair<const char *, const char *>> {};

TEST_P(Reaches, TheBall) {
  Outcome o = run_scenario(GetParam().second);
  ASSERT_EQ(o.error, "");
  EXPECT_TRUE(o.stopped) << "no STOP within 60 s of sim time (t=" << o.t << ")";
  EXPECT_LE(o.distance, 0.25);
  EXPECT_LE(std::abs(o.bearing), 10 * M_PI / 180);
  EXPECT_EQ(o.overlap, 0) << "Turn and GoStraight active together";
  std::printf("[ scenario %s ] reached in %.1f s: %.3f m, %.1f deg\n", GetParam().first, o.t,
              o.distance, o.bearing * 180 / M_PI);
}

INSTANTIATE_TEST_SUITE_P(
    Scenarios, Reaches,
    ::testing::Values(
        std::make_pair("ahead", "ball = { x = 1.5, y = 0.0 }\n"),
        std::make_pair("left", "ball = { x = 1.0, y = 1.2 }\n"),
        std::make_pair("right", "robot = { theta = 0.3 }\nball = { x = 1.2, y = -1.0 }\n"),
        std::make_pair("behind", "robot = { theta = 3.0 }\nball = { x = 1.0, y = 0.3 }\n"),
        std::make_pair("far", "robot = { x = -2.0 }\nball = { x = 1.5, y = 0.5 }\n"),
        std::make_pair("rolling", "ball = { x = 1.2, y = -0.3, vx = 0.0, vy = 0.25 }\n"),
        // Where SEARCH used to fail or take long: at the feet (the bottom camera's ring), far
        // (7 m), kicked across the path, and with the V4 head's wider cameras.
        std::make_pair("feet_front", "ball = { x = 0.15, y = 0.0 }\n"),
        std::make_pair("feet_behind", "robot = { theta = 3.14159 }\nball = { x = 0.3, y = 0.0 }\n"),
        std::make_pair("feet_right", "ball = { x = 0.0, y = -0.3 }\n"),
        std::make_pair("seven_m", "robot = { x = -3.5, y = -2.0 }\nball = { x = 3.0, y = 0.5 }\n"),
        std::make_pair("kicked", "ball = { x = 2.0, y = -1.0, vx = 0.0, vy = 0.8 }\n"),
        std::make_pair("v4_camera", "camera = \"v4\"\nball = { x = 1.5, y = -0.8 }\n"),
        // The articulated Nao (the scenario says so: fb-eval adds the walking engine fb-walk),
        // the same tree unchanged: off to the left, so it turns, walks and stops on its legs.
        std::make_pair("nao_model", "model = \"nao\"\nball = { x = 1.2, y = 0.5 }\n")),
    [](auto &i) { return std::string(i.param.first); });

// Two FollowBall trees on one blackboard, no code changed: the first as always, the second
// launched from launch/followball_second_robot.toml as shipped (its components renamed, its
// robot's names under nao2/ through remap), one fb-sim with two robots in lockstep, each in a
// world of its own with its own ball. Each robot reaches its ball, commanded by its own tree only.
TEST(TwoRobots, TwoFollowBallTreesThroughRemapEachReachTheirOwnBall) {
  const std::string second = std::string(FB_SOURCE_DIR) + "/launch/followball_second_robot.toml";
  auto cfg = fb::launch::load_launch(second);
  ASSERT_TRUE(cfg) << cfg.message();
  for (auto root : fb::nao::kRobotRoots) { // every name of the robot's is renamed, none missed
    bool found = false;
    for (auto &[from, to] : cfg->procs[0].remap)
      found |= from == root && to == "nao2/" + std::string(root);
    EXPECT_TRUE(found) << root << " is not remapped to nao2/ in " << second;
  }
  Fbd fbd({"--clock", "external"});
  ASSERT_TRUE(fbd.ready());
  Child first = launch_followball(fbd);
  Child two({bin("fb-launch"), second, "--name", fbd.name(), "--attach"});
  auto bb = fbd.attach("probe");
  ASSERT_TRUE(eventually([&] {
    auto c = component(bb, "FollowBall2");
    return c && c->state == ComponentState::active;
  }));
  std::string s1 = "/tmp/" + unique_name("one") + ".toml",
              s2 = "/tmp/" + unique_name("two") + ".toml";
  std::ofstream(s1) << "ball = { x = 1.2, y = 0.5 }\n";
  std::ofstream(s2) << "robot = { theta = 0.5 }\nball = { x = 1.0, y = -0.9 }\n";
  auto sim = run_capture({bin("fb-sim"), "-b", fbd.name(), "--lockstep", "--scenario", s1,
                          "--robot", "nao2=" + s2, "--duration", "60", "--until",
                          "FollowBall/state=STOP", "--until", "FollowBall2/state=STOP"},
                         std::chrono::milliseconds(240000));
  ASSERT_EQ(sim.rc, 0) << sim.err;
  auto num = [&](const std::string &n) {
    auto v = bb.get(n);
    return v && v->seq ? std::get<double>(v->value) : 1e9;
  };
  for (const char *ns : {"", "nao2/"}) {
    std::string p = ns;
    EXPECT_LE(num(p + "sim/ball_distance"), 0.25) << p << "sim/ball_distance";
    EXPECT_LE(std::abs(num(p + "sim/ball_bearing")), 10 * M_PI / 180) << p << "sim/ball_bearing";
  }
  std::printf("[ two robots ] %.3f m and %.3f m from their balls at t = %.1f s\n",
              num("sim/ball_distance"), num("nao2/sim/ball_distance"), num("sim/time_s"));
  // Each robot's commands came from its own tree: the legs' and the neck's writers.
  auto writer = [&](const std::string &n) {
    auto v = bb.get(n);
    return v ? v->writer : std::string("?");
  };
  EXPECT_EQ(writer("HeadYaw/velocity"), "Head");
  EXPECT_EQ(writer("nao2/HeadYaw/velocity"), "Head2");
  EXPECT_TRUE(writer("Walk/target") == "Turn" || writer("Walk/target") == "GoStraight")
      << writer("Walk/target");
  EXPECT_TRUE(writer("nao2/Walk/target") == "Turn2" || writer("nao2/Walk/target") == "GoStraight2")
      << writer("nao2/Walk/target");
  EXPECT_EQ(writer("BallPerception2/ball"), "BallPerception2");
  unlink(s1.c_str());
  unlink(s2.c_str());
}

// fbctl order: the FollowBall tree as its contracts and links order it, and as each component
// published its order when it was activated (the same, nothing stale). Head reads nothing
// BallPerception writes but through FollowBall's links (Head/pan <- BallPerception/x).
TEST(StepOrder, FbctlOrderShowsTheTreeAsItsContractsAndLinksOrderIt) {
  Fbd fbd({"--clock", "external"});
  ASSERT_TRUE(fbd.ready());
  Child comps = launch_followball(fbd);
  auto r = run_capture({bin("fbctl"), "-b", fbd.name(), "order", "--json"});
  ASSERT_EQ(r.rc, 0) << r.err;
  auto j = nlohmann::json::parse(r.out, nullptr, false);
  ASSERT_TRUE(j.is_object()) << r.out;
  std::map<std::string, nlohmann::json> row;
  for (auto &c : j["components"])
    row[c["name"].get<std::string>()] = c;
  ASSERT_EQ(row.size(), 5u) << r.out;
  EXPECT_EQ(row["BallPerception"]["order"], 0);
  EXPECT_EQ(row["FollowBall"]["order"], 1);
  EXPECT_EQ(row["Head"]["order"], 2);
  EXPECT_EQ(row["Turn"]["order"], 2);
  auto after = row["Head"]["after"].get<std::vector<std::string>>();
  EXPECT_NE(std::find(after.begin(), after.end(), "BallPerception"), after.end()) << r.out;
  for (const char *active : {"BallPerception", "Head", "FollowBall"})
    EXPECT_EQ(row[active]["published"], row[active]["order"]) << active << ": " << r.out;
  EXPECT_TRUE(row["Turn"]["published"].is_null()) << "never activated yet: " << r.out;
  auto text = run_capture({bin("fbctl"), "-b", fbd.name(), "order"});
  EXPECT_NE(text.out.find("COMPONENT"), std::string::npos) << text.out;
}

TEST(Pid, ProportionalIntegralDerivativeLimitsAndAntiWindup) {
  Pid p({2.0, 0, 0, -1, 1});
  EXPECT_DOUBLE_EQ(p.update(0.25, 0, 0.1), 0.5);
  EXPECT_DOUBLE_EQ(p.update(5.0, 0, 0.1), 1.0) << "output limit";
  Pid i({0, 1.0, 0, -1, 1});
  for (int k = 0; k < 100; ++k)
    i.update(1.0, 0, 0.1); // saturates after 1 s
  EXPECT_LE(i.integral(), 1.1) << "anti-windup: no growth while saturated";
  EXPECT_LT(i.update(-1.0, 0, 0.1), 1.0) << "comes off the limit at once";
  Pid d({0, 0, 1.0, -10, 10});
  d.update(0, 0, 0.1);
  EXPECT_DOUBLE_EQ(d.update(1.0, 0.5, 0.1), -5.0) << "derivative on the measurement";
  EXPECT_DOUBLE_EQ(d.update(-3.0, 0.5, 0.1), 0.0) << "a setpoint jump does not kick";
}

// [perception] 3: the first feet sweep goes edge to edge, so a ball at the feet 0.3 m to the right
// is found before it ends (Head/sweeps still 0 when FollowBall leaves SEARCH); it counted the way
// to the left edge as a sweep and left that ball for a turn (10.5 s to STOP before, 4.5 s after).
TEST(Search, ABallAtTheFeetOnTheRightIsFoundWithinOneSweep) {
  Fbd fbd{{"--clock", "external"}};
  ASSERT_TRUE(fbd.ready());
  Child comps = launch_followball(fbd);
  std::string scen = "/tmp/" + unique_name("feet") + ".scen.toml";
  std::ofstream(scen) << "ball = { x = 0.0, y = -0.3 }\n";
  auto r = run_capture({bin("fb-sim"), "-b", fbd.name(), "--lockstep", "--scenario", scen,
                        "--duration", "10", "--until", "FollowBall/state=TURN"},
                       std::chrono::milliseconds(120000));
  unlink(scen.c_str());
  ASSERT_EQ(r.rc, 0) << r.err;
  auto bb = fbd.attach("probe");
  auto at = bb.get("sim/until_at"), sweeps = bb.get("Head/sweeps"), t = bb.get("sim/time_s");
  ASSERT_TRUE(at && at->seq) << "FollowBall never left SEARCH for TURN in 10 s";
  ASSERT_TRUE(t && t->seq);
  // Head/sweeps is written when a sweep ends: never written, none ended.
  EXPECT_TRUE(!sweeps || !sweeps->seq || to_string(sweeps->value) == "0")
      << "a whole sweep ended before the ball: " << to_string(sweeps->value);
  EXPECT_LT(std::stod(to_string(t->value)), 2.5) << "the first sweep is ~1.5 s";
}

// [perception] 3: the final alignment converges without oscillating: a ball at the feet 16 deg
// off is faced within 2.5 s, the bearing never swinging past 2 deg the other way (it swung
// +-8 deg for 3.5 s when the 2 Hz decision turned the body; now BallPerception's 10 Hz bearing
// is connected to Turn/rotation while aligning).
TEST(Search, TheFinalAlignmentConvergesWithoutOscillating) {
  std::string name = unique_name("align"), dir = "/tmp/" + name;
  std::string scen = dir + ".scen.toml", out = dir + ".json";
  std::ofstream(scen) << "ball = { x = 0.2, y = 0.0575 }\n";
  ASSERT_EQ(mkdir(dir.c_str(), 0755), 0);
  auto r = run_capture({bin("fb-eval"), "--scenario", scen, "--json", out, "--trace", dir},
                       std::chrono::milliseconds(240000));
  ASSERT_EQ(r.rc, 0) << r.err;
  auto j = nlohmann::json::parse(slurp_file(out), nullptr, false);
  ASSERT_TRUE(j.is_object() && j["per_run"].size() == 1) << slurp_file(out);
  EXPECT_TRUE(j["per_run"][0]["success"].get<bool>()) << j["per_run"][0];
  EXPECT_LT(j["per_run"][0]["time_s"].get<double>(), 2.5);
  std::ifstream csv(dir + "/" + name + ".csv");
  std::string line;
  std::getline(csv, line); // t,...,ball_bearing (the last column)
  double worst_other_way = 0;
  int rows = 0;
  while (std::getline(csv, line)) {
    double bearing = std::stod(line.substr(line.rfind(',') + 1));
    worst_other_way = std::max(worst_other_way, -bearing); // the ball starts on the left (+)
    ++rows;
  }
  EXPECT_GT(rows, 100);
  EXPECT_LT(worst_other_way, 2 * M_PI / 180) << "it overshot";
  std::filesystem::remove_all(dir);
  unlink(scen.c_str());
  unlink(out.c_str());
}

// fb-eval --component: a user's own component judged in the tree's place. The Python
// BallPerception (examples/python/) aligns to the ball at the feet as the C++ one does: its ground
// bearing drives Turn in the final alignment. A wrong NAME or BINARY is one line, exit 1.
TEST(FbEval, AComponentIsReplacedByTheUsersOwn) {
  const std::string py = std::string(FB_BIN_DIR) + "/../python";
  if (access((py + "/followball/__init__.py").c_str(), F_OK) != 0)
    GTEST_SKIP() << "no Python package in this build";
  std::string name = unique_name("pyalign"), scen = "/tmp/" + name + ".scen.toml",
              out = "/tmp/" + name + ".json";
  std::ofstream(scen) << "ball = { x = 0.2, y = 0.0575 }\n";
  const std::string example = std::string(FB_SOURCE_DIR) + "/examples/python/ball_perception.py";
  setenv("PYTHONPATH", py.c_str(), 1); // inherited by the runs' processes
  auto r = run_capture({bin("fb-eval"), "--scenario", scen, "--json", out, "--component",
                        "BallPerception=" + example},
                       std::chrono::milliseconds(240000));
  unsetenv("PYTHONPATH");
  ASSERT_EQ(r.rc, 0) << r.err;
  auto j = nlohmann::json::parse(slurp_file(out), nullptr, false);
  ASSERT_TRUE(j.is_object() && j["per_run"].size() == 1) << slurp_file(out);
  EXPECT_EQ(j["components"]["BallPerception"], example);
  EXPECT_TRUE(j["per_run"][0]["success"].get<bool>()) << j["per_run"][0];
  EXPECT_LT(j["per_run"][0]["time_s"].get<double>(), 2.5) << "aligned as the C++ one does";
  for (auto [arg, said] :
       {std::pair{"Ballperception=x", "no component 'Ballperception' in the FollowBall tree (did "
                                      "you mean 'BallPerception'?)"},
        {"BallPerception", "expected NAME=BINARY"},
        {"BallPerception=./no/such.py", "expected an executable file"}}) {
    auto bad = run_capture({bin("fb-eval"), "--scenario", scen, "--component", arg},
                           std::chrono::milliseconds(10000));
    EXPECT_EQ(bad.rc, 1) << arg;
    EXPECT_NE(bad.err.find(std::string("fb-eval: --component ") + arg + ": " + said),
              std::string::npos)
        << bad.err;
  }
  // A replacement that never registers: fb-launch ends the run, and fb-eval says so at once.
  auto t0 = std::chrono::steady_clock::now();
  auto dead = run_capture({bin("fb-eval"), "--scenario", scen, "--json", out, "--component",
                           "BallPerception=/bin/true"},
                          std::chrono::milliseconds(60000));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(30)) << dead.err;
  EXPECT_NE(dead.err.find("fb-launch ended (exit 1) before fb-sim was done"), std::string::npos)
      << dead.err;
  auto jd = nlohmann::json::parse(slurp_file(out), nullptr, false);
  ASSERT_TRUE(jd.is_object()) << slurp_file(out);
  EXPECT_FALSE(jd["per_run"][0]["success"].get<bool>());
  unlink(scen.c_str());
  unlink(out.c_str());
}

TEST(FbEval, RunsRandomScenariosAndWritesTheJson) {
  std::string json = "/tmp/" + unique_name("eval") + ".json",
              png = "/tmp/" + unique_name("eval") + ".png";
  pid_t p = spawn({bin("fb-eval"), "--random", "2", "--seed", "3", "--json", json, "--png", png});
  ASSERT_EQ(exit_code(wait_exit(p, std::chrono::milliseconds(240000))), 0);
  std::ifstream f(json);
  std::string js((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  for (const char *k :
       {"\"profile\": \"paper\"", "\"runs\": 2", "\"successes\"", "\"success_rate\"",
        "\"time_to_ball_s\"", "\"oracle_ratio_p50\"", "\"turn_gostraight_overlap_cycles\": 0",
        "\"head_limit_violations\": 0", "\"categories\"", "\"per_run\""})
    EXPECT_NE(js.find(k), std::string::npos) << k << " in " << js;
  EXPECT_EQ(access(png.c_str(), F_OK), 0);
  // Two at a time: the same runs end the same way (lockstep), each reported in its place.
  std::string json2 = json + ".jobs2";
  auto r =
      run_capture({bin("fb-eval"), "--random", "2", "--seed", "3", "--jobs", "2", "--json", json2},
                  std::chrono::milliseconds(240000));
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("fb-eval: [2/2] random_1 "), std::string::npos) << r.err;
  auto one = nlohmann::json::parse(js), two = nlohmann::json::parse(slurp_file(json2));
  ASSERT_EQ(two["per_run"].size(), 2u);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(two["per_run"][i]["name"], one["per_run"][i]["name"]);
    EXPECT_EQ(two["per_run"][i]["time_s"], one["per_run"][i]["time_s"]) << i;
    EXPECT_EQ(two["per_run"][i]["distance_m"], one["per_run"][i]["distance_m"]) << i;
  }
  unlink(json.c_str());
  unlink(json2.c_str());
  unlink(png.c_str());
}

// --profile hard and --trace: each run's CSV and top-down PNG, a progress line per run, the
// categories of the report; an unwritable trace directory is one line before anything runs.
TEST(FbEval, HardProfileWithATracePerRun) {
  std::string name = unique_name("evh"), dir = "/tmp/" + name, json = dir + ".json";
  auto r = run_capture({bin("fb-eval"), "--profile", "hard", "--random", "2", "--seed", "11",
                        "--trace", dir, "--json", json},
                       std::chrono::milliseconds(240000));
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("fb-eval: [1/2] random_0 "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("fb-eval: [2/2] random_1 "), std::string::npos) << r.err;
  auto j = nlohmann::json::parse(slurp_file(json));
  EXPECT_EQ(j["profile"], "hard");
  int rows = 0;
  for (auto &c : j["categories"])
    rows += c["by"] == "distance" ? c["runs"].get<int>() : 0;
  EXPECT_EQ(rows, 2) << "each run in one distance ring";
  for (const char *run : {"random_0", "random_1"}) {
    std::string csv = slurp_file(dir + "/" + run + ".csv");
    EXPECT_EQ(csv.rfind("t,robot_x,robot_y", 0), 0u) << csv.substr(0, 80);
    EXPECT_GT(std::count(csv.begin(), csv.end(), '\n'), 100) << "a row every 10 ms";
    EXPECT_EQ(access((dir + "/" + run + ".png").c_str(), F_OK), 0);
    unlink((dir + "/" + run + ".csv").c_str());
    unlink((dir + "/" + run + ".png").c_str());
  }
  // Each drawn scenario is kept, and runs again to the same end (lockstep is deterministic).
  std::string scen = dir + "/random_0.scen.toml", json2 = dir + "_again.json";
  EXPECT_EQ(slurp_file(scen).rfind("robot = {", 0), 0u);
  r = run_capture({bin("fb-eval"), "--scenario", scen, "--json", json2},
                  std::chrono::milliseconds(120000));
  ASSERT_EQ(r.rc, 0) << r.err;
  auto again = nlohmann::json::parse(slurp_file(json2));
  EXPECT_EQ(again["per_run"][0]["success"], j["per_run"][0]["success"]);
  EXPECT_EQ(again["per_run"][0]["time_s"], j["per_run"][0]["time_s"]);
  unlink(scen.c_str());
  unlink((dir + "/random_1.scen.toml").c_str());
  unlink(json2.c_str());
  rmdir(dir.c_str());
  unlink(json.c_str());
  r = run_capture({bin("fb-eval"), "--random", "1", "--trace", "/proc/none"});
  EXPECT_EQ(r.rc, 1);
  EXPECT_EQ(r.err, "fb-eval: --trace /proc/none: cannot write there\n");
}

// A scenario file gets the oracle too (where the ball starts, from the file); a bad one is one line
// naming file, line and key, exit 1, and nothing runs.
TEST(FbEval, ScenarioFilesGetAnOracleAndABadOneRunsNothing) {
  std::string name = unique_name("evs");
  std::string good = "/tmp/" + name + ".good.toml", bad = "/tmp/" + name + ".bad.toml",
              json = "/tmp/" + name + ".json";
  std::ofstream(good) << "robot = { theta = 1.5707963 }\nball = { x = 0.0, y = 0.2 }\n";
  std::ofstream(bad) << "ball = { x = \"far\" }\n";
  auto r = run_capture({bin("fb-eval"), "--scenario", good, bad, "--json", json});
  EXPECT_EQ(r.rc, 1);
  EXPECT_EQ(r.err, "fb-eval: " + bad + ":1: key 'ball.x': expected a number\n");
  EXPECT_NE(access(json.c_str(), F_OK), 0) << "nothing ran";
  r = run_capture({bin("fb-eval"), "--scenario", good, "--json", json},
                  std::chrono::milliseconds(240000));
  ASSERT_EQ(r.rc, 0) << r.err;
  auto j = nlohmann::json::parse(slurp_file(json));
  auto &run = j["per_run"][0];
  EXPECT_NEAR(run["start_distance_m"].get<double>(), 0.2, 1e-9);
  EXPECT_NEAR(run["start_bearing_deg"].get<double>(), 0.0, 1e-4) << "straight ahead of it";
  EXPECT_GT(run["oracle_s"].get<double>(), 0.0);
  for (auto &f : {good, bad, json})
    unlink(f.c_str());
}

// FollowBall alone, its children stood in for by test components (same names and actuators), the
// robot's state injected on the blackboard: every transition of the FSM.
TEST(FollowBallFsm, TransitionsFromInjectedInputs) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("injector");
  std::vector<pid_t> kids;
  for (auto [n, a] : std::vector<std::pair<const char *, const char *>>{
           {"BallPerception", ""}, {"Head", "head"}, {"Turn", "legs"}, {"GoStraight", "legs"}}) {
    std::vector<std::string> argv{bin("fb-stub-component"), "-b", fbd.name(), "--name", n};
    if (*a)
      argv.insert(argv.end(), {"--actuators", a});
    kids.push_back(spawn(argv));
  }
  kids.push_back(spawn({bin("fb-followball"), "-b", fbd.name()}));
  for (const char *n : {"BallPerception", "Head", "Turn", "GoStraight", "FollowBall"})
    ASSERT_TRUE(eventually([&] {
      auto c = component(bb, n);
      return c && c->state == ComponentState::inactive;
    })) << n;
  auto set = [&](const char *n, Value v) { ASSERT_TRUE(bb.set(n, v)) << n; };
  auto state_is = [&](const char *s) {
    return eventually([&] {
      auto v = bb.get("FollowBall/state");
      return v && v->seq && to_string(v->value) == s;
    });
  };
  // The percept is one record [x, y, n, seen, frame]: what FollowBall reads.
  std::vector<double> ball{0, 0, 0, 0, 0};
  auto set_ball = [&](int field, double v) {
    ball[std::size_t(field)] = v;
    ASSERT_TRUE(bb.set("BallPerception/ball", Value{ball}));
  };
  auto active = [&](const char *n) { return component(bb, n)->state == ComponentState::active; };
  // What the real BallPerception and Head declare (the stand-ins do not).
  for (const char *n :
       {"BallPerception/x", "BallPerception/y", "Head/pan", "Head/tilt", "Head/seen"})
    set(n, 0.0);
  set("BallPerception/seen", false);
  set_ball(3, 0);
  set("HeadYaw/position", 0.0);
  set("HeadPitch/position", 0.1);
  set("Camera/active", std::string("top"));
  ASSERT_TRUE(activate(bb, "FollowBall", "injector", true));
  EXPECT_TRUE(state_is("SEARCH"));
  EXPECT_TRUE(eventually([&] { return active("Head") && active("BallPerception"); }));
  EXPECT_EQ(bb.links().size(), 3u) << "x -> pan, y -> tilt, seen -> seen";
  EXPECT_TRUE(std::get<bool>(bb.get("Head/scan")->value));
  // SEARCH looks at the feet first (bottom camera); one sweep later, near with the top camera.
  EXPECT_TRUE(eventually([&] { return to_string(bb.get("Camera/active")->value) == "bottom"; }));
  set("Head/sweeps", Value{std::int64_t(1)});
  EXPECT_TRUE(eventually([&] { return to_string(bb.get("Camera/active")->value) == "top"; }));
  // Ball seen far to the left (beyond yaw_arc: at a smaller bearing this far off WALK would arc
  // toward it): TURN, rotation negative (= left, the paper's sign).
  set_ball(3, 1);
  set("HeadYaw/position", 1.8);
  EXPECT_TRUE(state_is("TURN"));
  EXPECT_TRUE(eventually([&] { return active("Turn") && !active("GoStraight"); }));
  EXPECT_TRUE(eventually([&] { return std::get<double>(bb.get("Turn/rotation")->value) < -0.5; }));
  EXPECT_FALSE(std::get<bool>(bb.get("Head/scan")->value));
  // Facing it: WALK; GoStraight replaces Turn on the legs.
  set("HeadYaw/position", 0.02);
  EXPECT_TRUE(state_is("WALK"));
  EXPECT_TRUE(eventually([&] { return active("GoStraight") && !active("Turn"); }));
  EXPECT_DOUBLE_EQ(std::get<double>(bb.get("GoStraight/translation")->value), 1.0);
  // Looking down hard with the top camera and the ball low in the image, nearer than the top
  // camera's nearest ground at full pitch plus the margin (~0.6 m): switch to the bottom.
  set("HeadPitch/position", 0.5);
  set_ball(1, 0.8);
  EXPECT_TRUE(eventually([&] { return to_string(bb.get("Camera/active")->value) == "bottom"; }));
  // Bottom camera, pitch at the feet, straight ahead: STOP, both walk components off.
  set("HeadPitch/position", 0.45);
  EXPECT_TRUE(state_is("STOP"));
  EXPECT_TRUE(eventually([&] { return !active("GoStraight") && !active("Turn"); }));
  // Lost: SEARCH again, the feet first (bottom camera), then, a head sweep later, near with the
  // top camera (the stand-in Head does not sweep: its count is set here).
  set_ball(3, 0);
  EXPECT_TRUE(state_is("SEARCH"));
  EXPECT_TRUE(eventually([&] {
    auto r = bb.get("Head/scan_ring");
    return r && r->seq && std::get<std::int64_t>(r->value) == 0;
  }));
  EXPECT_EQ(to_string(bb.get("Camera/active")->value), "bottom");
  std::int64_t sweeps =
      bb.get("Head/sweeps")->seq ? std::get<std::int64_t>(bb.get("Head/sweeps")->value) : 0;
  set("Head/sweeps", Value{sweeps + 1});
  EXPECT_TRUE(eventually([&] { return to_string(bb.get("Camera/active")->value) == "top"; }));
  EXPECT_GE(std::get<std::int64_t>(bb.get("FollowBall/transitions")->value), 5);
  ASSERT_TRUE(deactivate(bb, "FollowBall", "injector", true));
  EXPECT_TRUE(eventually([&] { return !active("Head") && !active("BallPerception"); }))
      << "its subtree goes with it";
  for (pid_t k : kids) {
    kill(k, SIGTERM);
    wait_exit(k);
  }
}

// The step order within a tick is derived from the real contracts: FollowBall's commands reach
// Turn, GoStraight and Head in the tick it decides them.
TEST(StepOrder, FollowBallStepsBeforeTheControllersItCommands) {
  std::vector<Dataflow> df;
  for (const char *exe : {"ballperception", "head", "turn", "gostraight", "followball"}) {
    auto r = run_capture({bin(std::string("fb-") + exe), "--contract"});
    ASSERT_EQ(r.rc, 0) << exe;
    auto d = parse_dataflow(r.out.substr(0, r.out.find_last_not_of('\n') + 1));
    ASSERT_TRUE(d) << exe << ": " << r.out;
    df.push_back(*d);
  }
  auto so = step_orders(df);
  EXPECT_TRUE(so.cycle.empty());
  EXPECT_LT(so.order["BallPerception"], so.order["FollowBall"]);
  for (const char *c : {"Turn", "GoStraight", "Head"})
    EXPECT_LT(so.order["FollowBall"], so.order[c]) << c;
  // Live: a component derives its order when activated, from the contracts registered then.
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("op");
  std::vector<pid_t> kids;
  for (const char *exe : {"ballperception", "head", "turn", "gostraight", "followball"})
    kids.push_back(spawn({bin(std::string("fb-") + exe), "-b", fbd.name()}));
  for (const char *n : {"BallPerception", "Head", "Turn", "GoStraight", "FollowBall"})
    ASSERT_TRUE(eventually([&] {
      auto c = component(bb, n);
      return c && c->state == ComponentState::inactive;
    })) << n;
  ASSERT_TRUE(activate(bb, "Turn", "op", true));
  auto o = bb.get("Turn/step_order");
  ASSERT_TRUE(o);
  EXPECT_EQ(std::get<std::int64_t>(o->value), so.order["Turn"]);
  for (pid_t k : kids)
    kill(k, SIGTERM);
  for (pid_t k : kids)
    waitpid(k, nullptr, 0);
}
