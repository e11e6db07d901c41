// fb-sim as a process on a real blackboard: lockstep stepping of components on sim time,
// determinism, the nao_io commands executed, camera frames published, bad scenarios refused.
#include "fb_test_util.hpp"

#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>

#include "fb/activation.hpp"
#include "fb/nao/joints.hpp"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

using namespace fb;
using namespace fbtest;
using json = nlohmann::json;

namespace {

std::string slurp(const std::string &p) {
  return slurp_file(p);
}

std::string scenario(const std::string &body) {
  std::string file = "/tmp/" + unique_name("scen") + ".toml";
  std::ofstream(file) << body;
  return file;
}

int run_sim(const std::string &bb, std::vector<std::string> args, std::string *err = nullptr) {
  std::vector<std::string> argv{bin("fb-sim"), "-b", bb};
  argv.insert(argv.end(), args.begin(), args.end());
  auto r = run_capture(argv, std::chrono::milliseconds(120000));
  if (err)
    *err = r.err;
  return r.rc;
}

} // namespace

TEST(FbSim, LockstepStepsComponentsOnSimulatedTime) {
  Fbd fbd({"--clock", "external"});
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("tester");
  pid_t a = spawn({bin("fb-stub-component"), "-b", fbd.name(), "--name", "A", "--hz", "10"});
  ASSERT_TRUE(eventually([&] {
    auto c = component(bb, "A");
    return c && c->state == ComponentState::inactive;
  }));
  ASSERT_TRUE(activate(bb, "A", "tester", true));
  ASSERT_TRUE(eventually([&] { return bb.daemon_info().subscriptions >= 1; }));
  std::string err;
  EXPECT_EQ(run_sim(fbd.name(), {"--duration", "2"}, &err), 0) << err;
  EXPECT_EQ(std::get<double>(bb.get("sim/time_s")->value), 2.0);
  EXPECT_EQ(std::get<std::int64_t>(bb.get("A/out/steps")->value), 21) << "t = 0, 0.1, ..., 2.0 s";
  EXPECT_EQ(std::get<std::int64_t>(bb.get("Motion/Synchro")->value), 2000) << "ms";
  kill(a, SIGTERM);
  wait_exit(a);
}

TEST(FbSim, TheSameScenarioGivesTheSameTrajectory) {
  std::string scen = scenario("ball = { x = 1.2, y = -0.3, vx = -0.3, vy = 0.4 }\nrobot = { theta "
                              "= 0.5 }\nduration = 3\nnoise = 4\nseed = 9\n");
  std::string csv[2];
  for (int i = 0; i < 2; ++i) {
    Fbd fbd({"--clock", "external"});
    ASSERT_TRUE(fbd.ready());
    auto bb = fbd.attach("tester");
    ASSERT_TRUE(bb.set("Walk/target", std::vector<double>{0.5, 0, 0.3}));
    csv[i] = "/tmp/" + unique_name("traj") + ".csv";
    std::string err;
    ASSERT_EQ(run_sim(fbd.name(), {"--scenario", scen, "--csv", csv[i]}, &err), 0) << err;
  }
  std::string a = slurp(csv[0]), b = slurp(csv[1]);
  EXPECT_GT(std::count(a.begin(), a.end(), '\n'), 300);
  EXPECT_EQ(a, b) << "identical CSV";
  for (auto &c : csv)
    unlink(c.c_str());
  unlink(scen.c_str());
}

// [perception] 4: scenario events: the ball put elsewhere at t = 1 s, kicked where it lies at
// t = 2 s; and its friction: a kick on a stickier carpet stops sooner.
TEST(FbSim, ScenarioEventsMoveAndKickTheBall) {
  auto ball_at = [](const std::string &csv, double t) { // ball_x, ball_y of the row at time t
    std::istringstream in(slurp(csv));
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      std::vector<double> v;
      std::istringstream row(line);
      for (std::string cell; std::getline(row, cell, ',');)
        v.push_back(std::stod(cell));
      if (v.size() >= 8 && v[0] >= t - 1e-9)
        return std::make_pair(v[6], v[7]);
    }
    return std::make_pair(double(NAN), double(NAN));
  };
  std::string csv[2];
  for (int i = 0; i < 2; ++i) {
    std::string scen = scenario(std::string("duration = 5\nball = { x = 1, y = 0, friction = ") +
                                (i ? "1.2" : "0.4") +
                                " }\n[[events]]\nt = 2\nkick = { vx = 0.6 }\n"
                                "[[events]]\nt = 1\nball = { x = 2, y = 0.5 }\n");
    Fbd fbd({"--clock", "external"});
    ASSERT_TRUE(fbd.ready());
    csv[i] = "/tmp/" + unique_name("events") + ".csv";
    std::string err;
    ASSERT_EQ(run_sim(fbd.name(), {"--scenario", scen, "--csv", csv[i]}, &err), 0) << err;
    unlink(scen.c_str());
  }
  auto before = ball_at(csv[0], 0.9), moved = ball_at(csv[0], 1.5), kicked = ball_at(csv[0], 5);
  EXPECT_NEAR(before.first, 1, 1e-3);
  EXPECT_NEAR(moved.first, 2, 1e-3) << "put at (2, 0.5) at t = 1";
  EXPECT_NEAR(moved.second, 0.5, 1e-3);
  EXPECT_GT(kicked.first, 2.2) << "kicked along x at t = 2";
  EXPECT_NEAR(kicked.second, 0.5, 0.02);
  EXPECT_LT(ball_at(csv[1], 5).first, kicked.first - 0.1) << "the stickier carpet stops it sooner";
  for (auto &c : csv)
    unlink(c.c_str());
}

// The articulated Nao in lockstep is as deterministic as the planar body: the same scenario
// gives the same trajectory, its joints' commands included.
TEST(FbSim, TheArticulatedNaoGivesTheSameTrajectoryTwice) {
  std::string scen = scenario("ball = { x = 0.4, y = 0.05, vx = -0.6 }\nduration = 2\nmodel = "
                              "\"nao\"\n");
  std::string csv[2];
  std::vector<double> knee[2];
  for (int i = 0; i < 2; ++i) {
    Fbd fbd({"--clock", "external"});
    ASSERT_TRUE(fbd.ready());
    auto bb = fbd.attach("tester");
    ASSERT_TRUE(bb.set("HeadYaw/velocity", 1.0));
    csv[i] = "/tmp/" + unique_name("traj") + ".csv";
    std::string err;
    ASSERT_EQ(run_sim(fbd.name(), {"--scenario", scen, "--csv", csv[i]}, &err), 0) << err;
    knee[i] = std::get<std::vector<double>>(bb.get("Joints/position")->value);
  }
  std::string a = slurp(csv[0]), b = slurp(csv[1]);
  EXPECT_GT(std::count(a.begin(), a.end(), '\n'), 150);
  EXPECT_EQ(a, b) << "identical CSV";
  EXPECT_EQ(knee[0], knee[1]);
  for (auto &c : csv)
    unlink(c.c_str());
  unlink(scen.c_str());
}

TEST(FbSim, ExecutesMotionCommandsAndPublishesCameraFrames) {
  Fbd fbd({"--clock", "external"});
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("tester");
  ASSERT_TRUE(bb.set("Walk/target", std::vector<double>{1, 0, 0}));
  ASSERT_TRUE(bb.set("HeadYaw/velocity", 9.0)); // over 8.27: clamped and counted
  ASSERT_TRUE(bb.set("HeadPitch/velocity", 0.0));
  std::string png = "/tmp/" + unique_name("top") + ".png";
  std::string err;
  // One command written once: a timeout longer than the run keeps it fresh throughout.
  ASSERT_EQ(run_sim(fbd.name(), {"--duration", "2", "--png", png, "--command-timeout", "5"}, &err),
            0)
      << err;
  auto robot = std::get<std::vector<double>>(bb.get("sim/robot")->value);
  EXPECT_GT(robot[0], 0.2) << "walked forward";
  EXPECT_LT(robot[0], 0.3) << "no faster than 0.15 m/s";
  EXPECT_NEAR(std::get<double>(bb.get("HeadYaw/position")->value), 2.0857, 1e-6) << "at its limit";
  EXPECT_GE(std::get<std::int64_t>(bb.get("sim/clamped")->value), 1);
  auto img = bb.view(bb.find("Camera/image").value()).value();
  EXPECT_EQ(img.header().width, 640u);
  EXPECT_EQ(img.header().height, 480u);
  EXPECT_EQ(img.header().format, PixelFormat::bgr8);
  EXPECT_NEAR(double(img.header().frame), 60, 2) << "30 fps for 2 s";
  // The top-down picture, read by OpenCV's PNG reader: the field's size at 80 px/m, lossless.
  cv::Mat pic = cv::imread(png, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(pic.empty()) << "a PNG that libpng reads: " << slurp(png).size() << " bytes";
  EXPECT_EQ(pic.type(), CV_8UC3);
  EXPECT_EQ(pic.cols, 832) << "(9 m + 2 x 0.7 m) x 80";
  EXPECT_EQ(pic.rows, 592) << "(6 m + 2 x 0.7 m) x 80";
  EXPECT_EQ(pic.at<cv::Vec3b>(0, 0), cv::Vec3b(40, 120, 30)) << "the carpet, B G R";
  unlink(png.c_str());
}

// The backend's own safety net: a walk or neck command nobody refreshes (its writer died, froze,
// or a tool wrote it once) stops the robot after --command-timeout (0.5 s by default).
TEST(FbSim, StaleCommandsStopTheRobot) {
  Fbd fbd({"--clock", "external"});
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("tester");
  ASSERT_TRUE(bb.set("Walk/target", std::vector<double>{1, 0, 0}));
  ASSERT_TRUE(bb.set("HeadYaw/velocity", 1.0));
  ASSERT_TRUE(bb.set("HeadPitch/velocity", 0.0));
  std::string err;
  ASSERT_EQ(run_sim(fbd.name(), {"--duration", "2"}, &err), 0) << err;
  auto robot = std::get<std::vector<double>>(bb.get("sim/robot")->value);
  EXPECT_LT(robot[0], 0.12) << "walked for about 0.5 s, not 2 s";
  EXPECT_GT(robot[0], 0.01) << "it did walk while the command was fresh";
  double yaw = std::get<double>(bb.get("HeadYaw/position")->value);
  EXPECT_LT(yaw, 0.7) << "the neck stopped after about 0.5 s at 1 rad/s";
  EXPECT_GT(yaw, 0.3);
  EXPECT_GE(std::get<std::int64_t>(bb.get("sim/stale_stops")->value), 2);
}

TEST(FbSim, BadScenariosAndModesAreRefusedNamingTheKey) {
  Fbd fbd({"--clock", "external"});
  ASSERT_TRUE(fbd.ready());
  struct Case {
    std::string body, expect;
  } cases[] = {{"ball = { x = \"far\" }\n", ":1: key 'ball.x': expected a number"},
               {"camera = \"v9\"\n", ":1: key 'camera': expected \"v3\" or \"v4\""},
               {"speed = 3\n", ":1: unknown key 'speed'"},
               // [perception] 4: sub-keys too, and head poses outside the joints' ranges
               {"robot = { x = 0, heading = 1 }\n",
                ":1: unknown key 'robot.heading' (expected x, y, theta)"},
               {"ball = { x = 1, fricton = 0.3 }\n",
                ":1: unknown key 'ball.fricton' (expected x, y, vx, vy, friction) (did you mean "
                "'friction'?)"},
               {"[ball]\nx = 1\nfriction = -1\n", ":3: key 'ball.friction': expected a "
                                                  "deceleration in 0..10 m/s^2"},
               {"auto_exposure = 1\n", ":1: key 'auto_exposure': expected true or false"},
               {"[[events]]\nt = 1\n", ":1: key 'events[0]': expected t >= 0 (seconds) and one of"},
               {"[[events]]\nt = 1\nkick = { vx = 1, x = 2 }\n",
                ":3: unknown key 'events[0].kick.x' (expected vx, vy)"},
               {"lightning = 0.5\n",
                ":1: unknown key 'lightning' (expected robot, head, ball, "
                "camera, field, noise, blur, lighting, auto_exposure, duration, "
                "seed, model, events) (did you mean 'lighting'?)"},
               {"head = { pich = 0.2 }\n", ":1: unknown key 'head.pich' (expected yaw, pitch) (did "
                                           "you mean 'pitch'?)"},
               {"head = { pitch = 0.9 }\n", ":1: key 'head.pitch': expected radians in"},
               {"head = { yaw = -3 }\n", ":1: key 'head.yaw': expected radians in"},
               {"duration = -1\n", "key 'duration': expected seconds > 0"},
               {"robot = 3\n", ":1: key 'robot': expected a table"},
               {"lighting = 9\n", "key 'lighting': expected a brightness factor in 0.1..3"},
               {"model = \"humanoid\"\n", ":1: key 'model': expected \"planar\""},
               {"[[[\n", ":1:"}};
  for (auto &c : cases) {
    std::string f = scenario(c.body), err;
    EXPECT_EQ(run_sim(fbd.name(), {"--scenario", f}, &err), 1) << c.body;
    EXPECT_NE(err.find(c.expect), std::string::npos) << err;
    unlink(f.c_str());
  }
  Fbd wall;
  ASSERT_TRUE(wall.ready());
  std::string err;
  EXPECT_EQ(run_sim(wall.name(), {"--lockstep", "--duration", "1"}, &err), 1);
  EXPECT_NE(err.find("--clock external"), std::string::npos) << err;
  EXPECT_EQ(run_sim(unique_name("none"), {"--duration", "1"}, &err), 4);
  EXPECT_NE(run_sim(wall.name(), {"--model", "box", "--duration", "1"}, &err), 0);
  EXPECT_NE(err.find("--model"), std::string::npos) << err;
  // An output file that cannot be written: one line naming it, exit 1, before anything runs.
  for (const char *opt : {"--csv", "--joints-csv"}) {
    EXPECT_EQ(run_sim(fbd.name(), {"--duration", "1", opt, "/nonexistent/dir/out.csv"}, &err), 1)
        << opt;
    EXPECT_NE(err.find("/nonexistent/dir/out.csv: cannot write there"), std::string::npos) << err;
  }
}

// --joints-csv: a row every 12 ms cycle, the measured and commanded angles of the 25 joints by
// name, IMU, FSRs and torso height; standing, the torso is about 0.32 m up and both feet carry.
TEST(FbSim, TheJointsTraceHasEveryCycleByName) {
  Fbd fbd({"--clock", "external"});
  ASSERT_TRUE(fbd.ready());
  std::string out = "/tmp/" + unique_name("joints") + ".csv", err;
  ASSERT_EQ(run_sim(fbd.name(), {"--model", "nao", "--duration", "1", "--joints-csv", out}, &err),
            0)
      << err;
  std::ifstream in(out);
  std::string header, line, last;
  std::getline(in, header);
  int rows = 0;
  while (std::getline(in, line))
    ++rows, last = line;
  unlink(out.c_str());
  EXPECT_EQ(header.rfind("t,q_HeadYaw,q_HeadPitch,", 0), 0u) << header;
  EXPECT_NE(header.find(",cmd_RAnkleRoll,"), std::string::npos) << header;
  EXPECT_NE(header.find(",fsr_r_rr,torso_height"), std::string::npos) << header;
  EXPECT_NEAR(rows, 1 / 0.012, 2);
  const auto cols = std::count(header.begin(), header.end(), ',');
  EXPECT_EQ(cols, 1 + 2 * 25 + 8 + 8) << header;
  EXPECT_EQ(std::count(last.begin(), last.end(), ','), cols) << last;
  const double h = std::stod(last.substr(last.rfind(',') + 1));
  EXPECT_NEAR(h, 0.32, 0.03) << "torso height";
}

// The articulated Nao's joint-level contract (fb/nao/joints.hpp) as an operator meets it: fbctl
// lists it, every sensor comes at LoLA's 83 Hz, a joint is driven by writing its command, and a
// command left to go stale gives the standing posture back.
TEST(FbSim, TheArticulatedNaoPublishesTheJointContractAt83Hz) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("tester");
  pid_t sim =
      spawn({bin("fb-sim"), "-b", fbd.name(), "--model", "nao", "--realtime", "--scenario",
             std::string(FB_SOURCE_DIR) + "/launch/demo_scenario.toml", "--duration", "30"});
  ASSERT_TRUE(eventually([&] {
    auto c = bb.get("Joints/cycle"); // declared before its first write: no value until then
    const auto *n = c && c->seq ? std::get_if<std::int64_t>(&c->value) : nullptr;
    return n && *n > 20;
  }));
  auto ctl = [&](std::vector<std::string> a) {
    std::vector<std::string> argv{bin("fbctl"), "-b", fbd.name()};
    argv.insert(argv.end(), a.begin(), a.end());
    return run_capture(argv);
  };
  auto ls = ctl({"ls", "Joints/*"});
  for (const char *v :
       {"Joints/position", "Joints/current", "Joints/command", "Joints/stiffness", "Joints/cycle"})
    EXPECT_NE(ls.out.find(v), std::string::npos) << v << " in\n" << ls.out;
  for (std::size_t j = 0; j < fb::nao::v6::kJoints; ++j) // all 25, one by one
    EXPECT_NE(ls.out.find(fb::nao::joint_variable(j) + " "), std::string::npos)
        << fb::nao::joint_variable(j) << " in\n"
        << ls.out;
  auto knee = ctl({"get", "Joints/LKneePitch"});
  EXPECT_NEAR(std::stod(knee.out), fb::nao::kStandPosture[10], 0.05) << "rad, standing";
  for (const char *v :
       {"Joints/position", "Joints/current", "Joints/RAnkleRoll", "IMU/gyroscope",
        "IMU/accelerometer", "IMU/angles", "FSR/left", "FSR/right", "Joints/cycle"}) {
    auto hz = ctl({"hz", v, "--duration", "0.5", "--json"});
    ASSERT_EQ(hz.rc, 0) << v << ": " << hz.err;
    double rate = json::parse(hz.out)["rate_hz"].get<double>();
    EXPECT_GT(rate, 75.0) << v;
    EXPECT_LT(rate, 92.0) << v << " (one sample every 12 ms: 83.3 Hz)";
  }
  auto fsr = std::get<std::vector<double>>(bb.get("FSR/left")->value);
  ASSERT_EQ(fsr.size(), 4u);
  EXPECT_GT(fsr[0] + fsr[1] + fsr[2] + fsr[3], 1.5) << "kg: the left foot carries half the robot";
  // Joint by joint: the left arm forward, at full stiffness.
  std::vector<double> cmd(fb::nao::kStandPosture.begin(), fb::nao::kStandPosture.end());
  cmd[2] = 0.2; // LShoulderPitch
  auto arm = [&] { return std::get<std::vector<double>>(bb.get("Joints/position")->value)[2]; };
  ASSERT_TRUE(eventually([&] {
    (void)bb.set("Joints/command", cmd); // kept fresh (a command older than 0.5 s is stale)
    return std::abs(arm() - 0.2) < 0.03;
  })) << arm();
  // Left alone, the command goes stale: the arm goes back down to the standing posture.
  ASSERT_TRUE(eventually([&] { return std::abs(arm() - fb::nao::kStandPosture[2]) < 0.03; }))
      << arm();
  EXPECT_GE(std::get<std::int64_t>(bb.get("sim/stale_stops")->value), 1);
  auto angles = std::get<std::vector<double>>(bb.get("IMU/angles")->value);
  EXPECT_LT(std::abs(angles[0]), 0.1) << "the arm's swing did not throw it over";
  kill(sim, SIGTERM);
  EXPECT_EQ(wait_exit(sim), 0);
}

// --until with --hold: the session ends once the condition has held that long (not at once), and
// sim/until_at says when it began and where the ball was.
TEST(FbSim, UntilWithHoldEndsOnceTheConditionHeldThatLong) {
  Fbd fbd({"--clock", "external"});
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("tester");
  ASSERT_TRUE(bb.set("Flag/state", std::string("STOP")));
  std::string f = scenario("ball = { x = 0.6, y = 0.8 }\n"), err;
  EXPECT_EQ(run_sim(fbd.name(),
                    {"--scenario", f, "--no-camera", "--duration", "10", "--until",
                     "Flag/state=STOP", "--hold", "1.5"},
                    &err),
            0)
      << err;
  EXPECT_NEAR(std::get<double>(bb.get("sim/time_s")->value), 1.5, 1e-9);
  auto at = std::get<std::vector<double>>(bb.get("sim/until_at")->value);
  ASSERT_EQ(at.size(), 3u);
  EXPECT_EQ(at[0], 0.0) << "it held from the start";
  EXPECT_NEAR(at[1], 1.0, 1e-6) << "the ball's distance then";
  EXPECT_NEAR(at[2], std::atan2(0.8, 0.6), 1e-6) << "and bearing";
  EXPECT_EQ(run_sim(fbd.name(), {"--scenario", f, "--no-camera", "--duration", "10", "--until",
                                 "Flag/state=STOP"}),
            0);
  EXPECT_EQ(std::get<double>(bb.get("sim/time_s")->value), 0.0) << "no hold: at once";
  unlink(f.c_str());
}

// launch/nao_stand.toml as the README runs it: fb-posture holds the articulated Nao up at the
// joints, through the blackboard, in real time.
TEST(FbSim, TheNaoStandLaunchFileHoldsTheArticulatedNaoUp) {
  const std::string name = unique_name("stand");
  // By its name in the share folder (the build tree's mirrors the install's), from wherever
  // the test runs: the file names its scenario by ${launch_dir}.
  pid_t launch = spawn({bin("fb-launch"), "nao_stand", "-n", name, "--duration", "6"});
  std::optional<Blackboard> bb;
  ASSERT_TRUE(eventually([&] {
    if (auto b = Blackboard::attach(name, "tester"))
      bb.emplace(std::move(*b));
    return bb.has_value();
  }));
  ASSERT_TRUE(eventually([&] {
    auto c = bb->get("Joints/command");
    auto p = component(*bb, "Posture");
    return c && c->seq > 150 && p && p->state == ComponentState::active;
  })) << "Posture writes the joints' commands at 83 Hz";
  auto angles = std::get<std::vector<double>>(bb->get("IMU/angles")->value);
  EXPECT_LT(std::abs(angles[0]), 0.1) << "upright";
  EXPECT_LT(std::abs(angles[1]), 0.25) << "upright (StandInit leans a little forward)";
  EXPECT_NEAR(std::get<double>(bb->get("Joints/LKneePitch")->value),
              fb::nao::kStandPosture[fb::nao::v6::index(fb::nao::v6::J::LKneePitch)], 0.05);
  bb.reset();
  EXPECT_EQ(wait_exit(launch), 0);
}

// docs/simulation.md's scenario example, as written there, is a scenario fb-sim runs (both models).
TEST(FbSim, TheReadmesScenarioExampleRuns) {
  const std::string readme = slurp(std::string(FB_SOURCE_DIR) + "/docs/simulation.md");
  const std::string open = "A scenario is a small TOML file:\n\n```toml\n";
  auto at = readme.find(open);
  ASSERT_NE(at, std::string::npos);
  at += open.size();
  const std::string body = readme.substr(at, readme.find("```", at) - at);
  EXPECT_NE(body.find("model = "), std::string::npos);
  const std::string f = scenario(body);
  for (const char *model : {"planar", "nao"}) {
    Fbd fbd({"--clock", "external"});
    ASSERT_TRUE(fbd.ready());
    std::string err;
    EXPECT_EQ(run_sim(fbd.name(), {"--scenario", f, "--model", model, "--duration", "0.5"}, &err),
              0)
        << model << ": " << err;
  }
  unlink(f.c_str());
}
