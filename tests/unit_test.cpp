// Pure logic, no fbd and no other process: names, image headers, the launch-file and scenario
// parsers, the bridge's patterns and topic choice, the PID. (ctest label unit.)
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>
#include <vector>

#include "bridge.hpp"
#include "fb/blob.hpp"
#include "fb/component.hpp"
#include "fb/nao/camera.hpp"
#include "fb/nao/io.hpp"
#include "fb/step_order.hpp"
#include "fb/types.hpp"
#include "fb/usage.hpp"
#include "follow_ball_fsm.hpp"
#include "launch_file.hpp"
#include "pid.hpp"
#include "scenario.hpp"

using namespace fb;

TEST(Names, VariableNamesAreCheckedAndTheErrorNamesTheInput) {
  EXPECT_TRUE(validate_name("BallPerception/x"));
  EXPECT_TRUE(validate_name("Head/param/kp"));
  for (const std::string &bad :
       std::vector<std::string>{"", "/x", "x//y", "x y", "a/b/", std::string(64, 'a')})
    EXPECT_FALSE(validate_name(bad)) << "'" << bad << "'";
  auto st = validate_name("Head/p\xff");
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("\\xff"), std::string::npos) << "escaped: " << st.message();
  EXPECT_EQ(printable("a\nb"), "a\\x0ab");
}

// Errors are values: nothing throws. value() of an error is a contract violation that names the
// error and aborts (as iceoryx's expected); value_or() is the way that never needs a check.
TEST(Results, ValueOfAnErrorIsACheckedContractViolation) {
  fb::Result<int> bad(fb::Errc::not_found, "no variable 'Head/pann'");
  EXPECT_EQ(bad.value_or(7), 7);
  EXPECT_EQ(fb::Result<int>(3).value_or(7), 3);
  EXPECT_DEATH((void)bad.value(), "followball: contract violation: Result::value\\(\\) of an "
                                  "error: no variable 'Head/pann'");
  // And error() of a value (it read another alternative of the variant, or threw).
  EXPECT_DEATH((void)fb::Result<int>(3).error(),
               "followball: contract violation: Result::error\\(\\) of a value");
}

// A component's look-ups by name are values too (they threw std::invalid_argument once).
TEST(Results, AComponentsLookUpsByNameAreValues) {
  struct Idle : fb::Component {
    void step() override {}
  } c;
  auto p = c.param("gian");
  ASSERT_FALSE(p);
  EXPECT_EQ(p.code(), fb::Errc::not_found);
  EXPECT_NE(p.message().find("'gian' is not a parameter"), std::string::npos) << p.message();
  auto h = c.port("./pann");
  ASSERT_FALSE(h);
  EXPECT_EQ(h.code(), fb::Errc::not_found);
  EXPECT_NE(h.message().find("'./pann' is not a port"), std::string::npos) << h.message();
}

TEST(Images, AHeaderMustAgreeWithItsBytes) {
  BlobHeader h{640 * 480 * 3, 640, 480, 640 * 3, PixelFormat::bgr8, 0, 0, 0};
  EXPECT_TRUE(validate_image(h, 640 * 480 * 3));
  EXPECT_FALSE(validate_image(h, 640 * 480 * 3 - 1)) << "fewer bytes than stride x height";
  h.stride = 640; // < width x 3
  EXPECT_FALSE(validate_image(h, 640 * 480 * 3));
  h.stride = 640 * 3;
  h.format = PixelFormat(99);
  EXPECT_FALSE(validate_image(h, 640 * 480 * 3)) << "unknown format";
}

TEST(LaunchFile, ParsesAndNamesFileLineAndKeyOnError) {
  auto parsed =
      launch::parse_launch("[blackboard]\nname = \"robot\"\n\n[[component]]\nname = \"Head\"\n"
                           "binary = \"fb-head\"\nfreq = 30\nparams = { kp = 2.0 }\n",
                           "t.toml");
  ASSERT_TRUE(parsed) << parsed.message();
  auto &c = *parsed;
  EXPECT_EQ(c.name, "robot");
  ASSERT_EQ(c.procs.size(), 1u);
  EXPECT_EQ(c.procs[0].name, "Head");
  EXPECT_EQ(c.procs[0].freq, 30);
  auto b = launch::parse_launch("[[component]]\nname = \"Head\"\nbinary = \"fb-head\"\nfreq = -1\n",
                                "t.toml");
  ASSERT_FALSE(b) << "freq -1 accepted";
  EXPECT_EQ(b.code(), Errc::invalid_argument);
  EXPECT_EQ(b.message().rfind("t.toml:4:", 0), 0u) << b.message();
  EXPECT_NE(b.message().find("freq"), std::string::npos) << b.message();
  auto syntax = launch::parse_launch("[[component\n", "t.toml");
  ASSERT_FALSE(syntax) << "a TOML syntax error is an error value, not an exception";
  EXPECT_EQ(syntax.message().rfind("t.toml:", 0), 0u) << syntax.message();
}

// NaN compares false with every bound, so a range written as two refusals let it through.
// The writer beside the parser: what it writes reads back as it was, whatever the strings hold.
TEST(LaunchFile, WhatTheWriterWritesTheParserReadsBackAsItWas) {
  launch::Config c;
  c.name = "robot", c.capacity = 2048, c.pools = {"4K:64", "1M:8"}, c.clock = "external";
  c.roots = {"FollowBall"};
  c.procs = launch::followball_components();
  c.procs[1].freq = 30,
  c.procs[1].params = {{"gain", Value{0.5}}, {"mode", Value{std::int64_t(2)}}, {"on", Value{true}}};
  c.procs[2].restart = "on-crash", c.procs[2].max_restarts = 3, c.procs[2].restart_window_s = 9.5;
  c.procs[3].cpus = {0, 1}, c.procs[3].priority = 20;
  c.procs[0].required = true;
  c.procs[0].log_level = "debug";
  c.log_level = "warn";
  c.procs[4].remap = {{"HeadYaw", "nao2/HeadYaw"}, {"Turn", "Turn2"}}; // in key order, as TOML's
  launch::Spec sim;
  sim.name = "sim", sim.binary = "fb-sim", sim.component = false, sim.optional = true;
  // A scenario path as a user may have it: quotes, a backslash, a newline, a non-ASCII name.
  sim.args = {"--scenario", "/tmp/my \"odd\" dir\\x\n/ballé.toml", "--duration", "62",
              "a literal ${x}"};
  c.procs.push_back(sim);
  std::string text = launch::write_launch(c);
  auto parsed = launch::parse_launch(text, "w.toml");
  ASSERT_TRUE(parsed) << parsed.message() << "\n" << text;
  const launch::Config &back = *parsed;
  EXPECT_EQ(back.name, c.name);
  EXPECT_EQ(back.capacity, c.capacity);
  EXPECT_EQ(back.pools, c.pools);
  EXPECT_EQ(back.clock, c.clock);
  EXPECT_EQ(back.roots, c.roots);
  EXPECT_EQ(back.log_level, c.log_level);
  ASSERT_EQ(back.procs.size(), c.procs.size()) << text;
  for (std::size_t i = 0; i < c.procs.size(); ++i) {
    const auto &a = c.procs[i], &b = back.procs[i];
    EXPECT_EQ(b.name, a.name);
    EXPECT_EQ(b.binary, a.binary);
    EXPECT_EQ(b.args, a.args) << text;
    EXPECT_EQ(b.freq, a.freq);
    EXPECT_EQ(b.component, a.component);
    EXPECT_EQ(b.restart, a.restart);
    EXPECT_EQ(b.max_restarts, a.max_restarts);
    EXPECT_EQ(b.restart_window_s, a.restart_window_s);
    EXPECT_EQ(b.cpus, a.cpus);
    EXPECT_EQ(b.priority, a.priority);
    EXPECT_EQ(b.required, a.required);
    EXPECT_EQ(b.optional, a.optional);
    EXPECT_EQ(b.log_level, a.log_level);
    EXPECT_EQ(b.remap, a.remap) << text;
    ASSERT_EQ(b.params.size(), a.params.size()) << a.name;
    for (auto &[k, v] : a.params) {
      auto it =
          std::find_if(b.params.begin(), b.params.end(), [&](auto &p) { return p.first == k; });
      ASSERT_NE(it, b.params.end()) << k;
      EXPECT_EQ(to_string(it->second), to_string(v)) << k;
      EXPECT_EQ(it->second.index(), v.index()) << k;
    }
  }
  EXPECT_EQ(launch::parse_launch(launch::write_launch({}), "empty.toml")->procs.size(), 0u);
}

// A name's first parts renamed: FROM itself or FROM/..., never a name that only starts alike; the
// longest FROM wins; a rule that is not two names is one line naming it.
TEST(Remap, RenamesFirstPartsTheLongestRuleWinning) {
  std::vector<Remap> rules{{"Head", "Head2"},
                           {"HeadYaw", "nao2/HeadYaw"},
                           {"Camera", "nao2/Camera"},
                           {"Camera/active", "Cam/active"}};
  EXPECT_EQ(remapped("Head", rules), "Head2");
  EXPECT_EQ(remapped("Head/pan", rules), "Head2/pan");
  EXPECT_EQ(remapped("HeadYaw/position", rules), "nao2/HeadYaw/position");
  EXPECT_EQ(remapped("HeadPitch/position", rules), "HeadPitch/position") << "only starts alike";
  EXPECT_EQ(remapped("Camera/image", rules), "nao2/Camera/image");
  EXPECT_EQ(remapped("Camera/active", rules), "Cam/active") << "the longer rule";
  EXPECT_EQ(remapped("Turn/rotation", {}), "Turn/rotation");
  auto r = parse_remap("Walk=nao2/Walk");
  ASSERT_TRUE(r) << r.message();
  EXPECT_EQ(r->from, "Walk");
  EXPECT_EQ(r->to, "nao2/Walk");
  for (const char *bad : {"Walk", "=x", "Walk=", "a b=c", "Walk=nao2//Walk"}) {
    auto e = parse_remap(bad);
    ASSERT_FALSE(e) << bad;
    EXPECT_NE(e.message().find("expected FROM=TO"), std::string::npos) << e.message();
  }
  // In a launch file: the file's table for every component, an entry's own rule winning.
  auto c = launch::parse_launch("[remap]\nHead = \"H2\"\nWalk = \"nao2/Walk\"\n"
                                "[[component]]\nname = \"A\"\nbinary = \"fb-head\"\n"
                                "remap = { Head = \"H3\" }\n"
                                "[[component]]\nname = \"B\"\nbinary = \"fb-turn\"\n",
                                "r.toml");
  ASSERT_TRUE(c) << c.message();
  using Rules = std::vector<std::pair<std::string, std::string>>;
  EXPECT_EQ(c->procs[0].remap, (Rules{{"Walk", "nao2/Walk"}, {"Head", "H3"}}));
  EXPECT_EQ(c->procs[1].remap, (Rules{{"Head", "H2"}, {"Walk", "nao2/Walk"}}));
  auto bad = launch::parse_launch("[[component]]\nname = \"A\"\nbinary = \"fb-head\"\n"
                                  "remap = { Head = \"a b\" }\n",
                                  "r.toml");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.message().rfind("r.toml:4:", 0), 0u) << bad.message();
  EXPECT_NE(bad.message().find("component[0].remap.Head"), std::string::npos) << bad.message();
}

TEST(LaunchFile, ALogLevelIsANamedLevelAtTheTopOrInAnEntry) {
  auto c = launch::parse_launch("log_level = \"WARNING\"\n[[component]]\nname = \"A\"\n"
                                "binary = \"fb-head\"\nlog_level = \"debug\"\n",
                                "l.toml");
  ASSERT_TRUE(c) << c.message();
  EXPECT_EQ(c->log_level, "warn") << "kept as its canonical name";
  EXPECT_EQ(c->procs[0].log_level, "debug");
  auto bad = launch::parse_launch("[[process]]\nname = \"p\"\nbinary = \"x\"\n"
                                  "log_level = \"loud\"\n",
                                  "l.toml");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.message(), "l.toml:4: key 'process[0].log_level': expected debug, info, warn, "
                           "error or fatal")
      << bad.message();
}

TEST(LaunchFile, RefusesNanAndInfWhereANumberIsExpected) {
  const std::string head = "[[component]]\nname = \"Head\"\nbinary = \"fb-head\"\n";
  for (const char *line : {"freq = nan", "freq = inf", "freq = -nan", "params = { kp = nan }",
                           "params = { kp = inf }", "restart = \"always\"\nrestart_window = inf"}) {
    auto b = launch::parse_launch(head + line + "\n", "t.toml");
    EXPECT_FALSE(b) << line << " accepted";
    EXPECT_EQ(b.message().rfind("t.toml:", 0), 0u) << b.message();
  }
}

// [daily-use] 1: a launch file names its inputs by its own folder and its outputs by the run
// directory, so it runs the same from the source tree, an install or anywhere else.
TEST(LaunchFile, SubstitutionsAreTheFilesFolderTheShareFolderAndTheRunDirectory) {
  launch::Places at{"/S/share", "/R/run"};
  auto c = launch::parse_launch("[[process]]\nname = \"sim\"\nbinary = \"tools/sim\"\n"
                                "args = [\"${launch_dir}/a.toml\", \"--png\", "
                                "\"${run_dir}/b.png\", \"${share}/c\", \"$HOME\", "
                                "\"echo $${HOME}/${share}\"]\n"
                                "[[process]]\nname = \"t\"\nbinary = \"/bin/true\"\n",
                                "/some/dir/x.toml", at);
  ASSERT_TRUE(c) << c.message();
  EXPECT_EQ(c->dir, "/some/dir");
  EXPECT_EQ(c->procs[0].binary, "/some/dir/tools/sim") << "a relative path is the file's folder's";
  EXPECT_EQ(c->procs[0].args,
            (std::vector<std::string>{"/some/dir/a.toml", "--png", "/R/run/b.png", "/S/share/c",
                                      "$HOME", "echo ${HOME}//S/share"}))
      << "$${ is a literal ${";
  EXPECT_EQ(c->procs[1].binary, "/bin/true");
  EXPECT_TRUE(c->uses_run_dir);
  auto none =
      launch::parse_launch("[[process]]\nname = \"t\"\nbinary = \"fb-sim\"\n", "y.toml", at);
  ASSERT_TRUE(none) << none.message();
  EXPECT_FALSE(none->uses_run_dir) << "no run directory made for a file that names none";
  EXPECT_EQ(none->procs[0].binary, "fb-sim") << "a bare name stays fb-launch's folder's";
  for (auto [arg, says] :
       {std::pair{"${run_dri}/a", "did you mean 'run_dir'?"}, {"${launch_dir", "'}' closing"}}) {
    auto b = launch::parse_launch("[[process]]\nname = \"t\"\nbinary = \"fb-sim\"\nargs = [\"" +
                                      std::string(arg) + "\"]\n",
                                  "z.toml", at);
    ASSERT_FALSE(b) << arg << " accepted";
    EXPECT_EQ(b.message().rfind("z.toml:4: key 'process[0].args'", 0), 0u) << b.message();
    EXPECT_NE(b.message().find(says), std::string::npos) << b.message();
  }
}

TEST(LaunchFile, ANameIsFoundInTheShareFolderAndAMisspeltOneGetsTheNearest) {
  auto share = std::filesystem::temp_directory_path() / ("fb-share-" + std::to_string(getpid()));
  std::filesystem::create_directories(share / "launch");
  std::ofstream(share / "launch" / "robot_walk.toml") << "";
  const std::string s = share.string(), want = s + "/launch/robot_walk.toml";
  EXPECT_EQ(launch::find_launch("robot_walk", s).value(), want);
  EXPECT_EQ(launch::find_launch("robot_walk.toml", s).value(), want);
  EXPECT_EQ(launch::find_launch("some/where.toml", s).value(), "some/where.toml")
      << "a path is itself; load_launch says what is wrong with it";
  auto miss = launch::find_launch("robot_wlak", s);
  ASSERT_FALSE(miss);
  EXPECT_NE(miss.message().find("did you mean 'robot_walk'?"), std::string::npos) << miss.message();
  auto far = launch::find_launch("kitchen", s);
  ASSERT_FALSE(far);
  EXPECT_NE(far.message().find("fb-launch --list"), std::string::npos) << far.message();
  EXPECT_EQ(launch::shared_launch_files(s), std::vector<std::string>{"robot_walk"});
  std::filesystem::remove_all(share);
}

TEST(Usage, DidYouMeanSuggestsANearNameOnly) {
  std::vector<std::string> params{"kp_pan", "kp_tilt", "max_speed"};
  EXPECT_EQ(fb::did_you_mean("kp_pann", params), " (did you mean 'kp_pan'?)");
  EXPECT_EQ(fb::did_you_mean("kp_tlit", params), " (did you mean 'kp_tilt'?)") << "a swap is one";
  EXPECT_EQ(fb::did_you_mean("MAX_SPEED", params), " (did you mean 'max_speed'?)");
  EXPECT_EQ(fb::did_you_mean("gain", params), "") << "nothing near: no noise";
  EXPECT_EQ(fb::did_you_mean("kp_pan", params), "") << "the name itself is no suggestion";
}

TEST(Scenario, ParsesAndNamesFileLineAndKeyOnError) {
  auto parsed =
      sim::parse_scenario("ball = { x = 2.0, y = 0.5 }\nduration = 10\nseed = 7\n", "s.toml");
  ASSERT_TRUE(parsed) << parsed.message();
  auto &s = *parsed;
  EXPECT_EQ(s.world.ball[0], 2.0);
  EXPECT_EQ(s.duration, 10);
  EXPECT_EQ(s.seed, 7u);
  auto b = sim::parse_scenario("ball = { x = \"far\" }\n", "s.toml");
  ASSERT_FALSE(b) << "a string accepted as a coordinate";
  EXPECT_EQ(b.message().rfind("s.toml:1:", 0), 0u) << b.message();
  EXPECT_NE(b.message().find("ball.x"), std::string::npos) << b.message();
}

TEST(BridgeRules, PatternsRatesAndWhichTopicAVariableTakes) {
  bridge::Pattern p;
  std::string err;
  ASSERT_TRUE(bridge::parse_pattern("--publish", "Camera/*@15", p, err));
  EXPECT_EQ(p.glob, "Camera/*");
  EXPECT_EQ(p.max_hz, 15);
  EXPECT_FALSE(bridge::parse_pattern("--publish", "Camera/*@0", p, err));
  EXPECT_NE(err.find("'Camera/*@0'"), std::string::npos) << err;
  EXPECT_FALSE(bridge::parse_pattern("--mirror", "@5", p, err));
  EXPECT_TRUE(bridge::glob_match("*", "Head/pan")) << "'*' matches '/' too";
  EXPECT_FALSE(bridge::glob_match("Head/*", "Turn/x"));
  EXPECT_TRUE(bridge::is_state("Head/state", Type::string));
  EXPECT_TRUE(bridge::is_state("Head/param/kp", Type::float64)) << "parameters are states";
  EXPECT_FALSE(bridge::is_state("BallPerception/x", Type::float64)) << "numbers stream";
  EXPECT_FALSE(bridge::is_state("Camera/image", Type::blob));
}

TEST(Pid, SaturatesWithoutWindingUp) {
  Pid pid({.kp = 1, .ki = 10, .kd = 0, .out_min = -1, .out_max = 1});
  for (int i = 0; i < 100; ++i)
    EXPECT_LE(pid.update(5.0, 0.0, 0.01), 1.0);
  double wound = pid.integral();
  EXPECT_LT(wound, 1.0) << "the integral stops growing while the output saturates";
  EXPECT_LT(pid.update(-0.5, 0.0, 0.01), 1.0) << "and the output comes off the limit at once";
}

// FollowBall's decisions without processes: the FSM as a pure function of what it sees.
TEST(FollowBallDecisions, SearchTurnWalkStopAndBackToSearch) {
  using namespace fb::followball;
  FsmParams p;
  FsmMemory m;
  m.state = FsmState::search;
  FsmInputs none;
  // The feet first (bottom camera), then near and far with the top one, a head sweep each.
  auto c = decide(m, none, p);
  EXPECT_EQ(c.state, FsmState::search);
  EXPECT_EQ(c.scan_ring, std::optional<std::int64_t>(0));
  EXPECT_EQ(c.camera_bottom, std::optional<bool>(true));
  EXPECT_FALSE(c.search_turn);
  none.bottom = true;
  none.head_sweeps = 1;
  c = decide(m, none, p);
  EXPECT_EQ(c.scan_ring, std::optional<std::int64_t>(1));
  EXPECT_EQ(c.camera_bottom, std::optional<bool>(false));
  EXPECT_FALSE(c.search_turn) << "not before two sweeps";
  none.bottom = false;
  none.head_sweeps = 2; // swept the feet and near without luck: turn in place too, left first
  c = decide(m, none, p);
  EXPECT_EQ(c.scan_ring, std::optional<std::int64_t>(2));
  EXPECT_TRUE(c.search_turn);
  EXPECT_DOUBLE_EQ(*c.rotation, -0.8);
  EXPECT_FALSE(decide(m, none, p).search_turn) << "once per SEARCH";
  // Seen far to the left (yaw 1 rad > yaw_turn): TURN left (negative rotation, the paper's sign).
  FsmInputs left{.seen = true, .x = 0, .y = 0, .yaw = 1.0, .pitch = 0.1, .bottom = false};
  c = decide(m, left, p);
  EXPECT_EQ(c.state, FsmState::turn);
  EXPECT_LT(*c.rotation, -0.5);
  // Hysteresis: 0.6 rad is inside yaw_turn but not yet below yaw_walk: still TURN.
  left.yaw = 0.6;
  EXPECT_EQ(decide(m, left, p).state, FsmState::turn);
  // Facing it: WALK at full speed, steering by the bearing (x corrects the neck's yaw).
  FsmInputs ahead{.seen = true, .x = 0.1, .y = 0, .yaw = 0.0, .pitch = 0.1, .bottom = false};
  c = decide(m, ahead, p);
  EXPECT_EQ(c.state, FsmState::walk);
  EXPECT_DOUBLE_EQ(*c.translation, 1.0);
  EXPECT_NEAR(*c.heading, p.steer_gain * 0.1 * p.half_fov, 1e-12) << "ball right: steer right";
  // Looking down hard, the ball low in the image: switch to the bottom camera.
  FsmInputs low{.seen = true, .x = 0, .y = 0.5, .yaw = 0, .pitch = 0.5, .bottom = false};
  EXPECT_EQ(decide(m, low, p).camera_bottom, std::optional<bool>(true));
  // Bottom camera, pitch at the feet, facing it, but the body still turning: not yet STOP (it
  // would drift on past the tolerance); TURN settles it, slowly this near.
  FsmInputs feet{.seen = true, .x = 0, .y = 0, .yaw = 0.02, .pitch = 0.45, .bottom = true};
  feet.body_rate = 0.3;
  c = decide(m, feet, p);
  EXPECT_EQ(c.state, FsmState::turn);
  EXPECT_LE(std::abs(*c.rotation), p.turn_near_max);
  feet.body_rate = 0.0; // stopped turning: STOP
  EXPECT_EQ(decide(m, feet, p).state, FsmState::stop);
  feet.yaw = 0.12; // slightly off: the STOP holds (yaw_hold)
  EXPECT_EQ(decide(m, feet, p).state, FsmState::stop);
  feet.yaw = 0.3; // the ball moved: no longer
  EXPECT_EQ(decide(m, feet, p).state, FsmState::turn);
  feet.yaw = 0.02;
  ASSERT_EQ(decide(m, feet, p).state, FsmState::stop);
  // Lost for more than lost_steps: SEARCH again.
  for (int i = 0; i < 2; ++i)
    EXPECT_EQ(decide(m, none, p).state, FsmState::stop);
  EXPECT_EQ(decide(m, none, p).state, FsmState::search);
}

TEST(FollowBallDecisions, SearchTurnsTowardTheLastSightingElseAlternates) {
  using namespace fb::followball;
  FsmParams p;
  FsmMemory m;
  m.state = FsmState::walk;
  // Seen on the right, then lost: SEARCH turns right (positive rotation).
  FsmInputs right{.seen = true, .x = 0.5, .y = 0, .yaw = -0.3, .pitch = 0.1, .bottom = false};
  decide(m, right, p);
  FsmInputs none;
  FsmCommands c;
  for (int i = 0; i < 3; ++i)
    c = decide(m, none, p);
  ASSERT_EQ(c.state, FsmState::search);
  none.head_sweeps = 2;
  c = decide(m, none, p);
  ASSERT_TRUE(c.search_turn);
  EXPECT_DOUBLE_EQ(*c.rotation, 0.8);
  // Long forgotten: the default side, and the other one the next time.
  FsmMemory old;
  old.state = FsmState::search;
  FsmInputs later;
  later.head_sweeps = 2;
  double first = *decide(old, later, p).rotation;
  old.state = FsmState::walk;
  old.lost = 10;
  decide(old, none, p); // back into SEARCH
  later.head_sweeps = 4;
  double second = *decide(old, later, p).rotation;
  EXPECT_DOUBLE_EQ(first, -second);
}

// By the ground distance (the tilt through the camera model): full speed far off, slower near
// the ball, STOP within stop_dist once facing it; the STOP holds while the ball stays within
// hold_dist, and ends when it rolls off.
TEST(FollowBallDecisions, SpeedFollowsTheDistanceAndTheStopHolds) {
  using namespace fb::followball;
  FsmParams p;
  FsmMemory m{FsmState::walk};
  FsmInputs in{.seen = true, .yaw = 0, .pitch = 0.3};
  in.ground_bearing = 0.0;
  in.ground_dist = 2.0;
  EXPECT_DOUBLE_EQ(*decide(m, in, p).translation, 1.0);
  in.ground_dist = 0.3;
  double near = *decide(m, in, p).translation;
  EXPECT_LT(near, 1.0);
  EXPECT_GE(near, p.walk_min);
  in.ground_dist = 0.2;
  EXPECT_EQ(decide(m, in, p).state, FsmState::stop);
  in.ground_dist = 0.24;
  EXPECT_EQ(decide(m, in, p).state, FsmState::stop) << "held within hold_dist";
  in.ground_dist = 0.4;
  EXPECT_EQ(decide(m, in, p).state, FsmState::walk) << "the ball rolled off";
}

// TURN is a PD on the bearing: the same bearing closing fast asks for less turn than a still one.
TEST(FollowBallDecisions, TurnIsDampedAsTheBearingCloses) {
  using namespace fb::followball;
  FsmParams p;
  FsmMemory still{FsmState::turn}, closing{FsmState::turn};
  FsmInputs in{.seen = true, .yaw = 0.8, .pitch = 0.1};
  decide(still, in, p);
  double a = *decide(still, in, p).rotation;
  in.yaw = 1.2;
  decide(closing, in, p);
  in.yaw = 0.8;
  double b = *decide(closing, in, p).rotation;
  EXPECT_LT(a, 0) << "the ball is left: turn left";
  EXPECT_LT(std::abs(b), std::abs(a));
}

// SEARCH that turned a full circle without a sighting walks on, then turns again.
// ... after one more look at the feet: never walking away from a ball just behind.
TEST(FollowBallDecisions, AFullCircleInVainWalksOnThenTurnsAgain) {
  using namespace fb::followball;
  FsmParams p;
  FsmMemory m{FsmState::search};
  FsmInputs none;
  none.head_sweeps = 2;
  ASSERT_TRUE(decide(m, none, p).search_turn);
  none.body_theta = 3.0;
  EXPECT_FALSE(decide(m, none, p).search_walk) << "half way round";
  none.body_theta = 6.2;
  auto c = decide(m, none, p);
  EXPECT_FALSE(c.search_walk) << "the feet once more first";
  EXPECT_EQ(*c.scan_ring, 0);
  EXPECT_TRUE(c.rotation) << "still turning while it looks";
  none.head_sweeps = 3; // the sweep under way ends (partly seen)
  EXPECT_FALSE(decide(m, none, p).search_walk);
  none.head_sweeps = 4; // a whole sweep of the feet
  c = decide(m, none, p);
  EXPECT_TRUE(c.search_walk);
  EXPECT_DOUBLE_EQ(*c.translation, 1.0);
  EXPECT_FALSE(c.rotation);
  for (int i = 0; i < p.explore_steps; ++i)
    EXPECT_FALSE(decide(m, none, p).search_turn);
  c = decide(m, none, p);
  EXPECT_TRUE(c.search_turn) << "walked explore_steps: turn again";
  EXPECT_TRUE(c.rotation);
}

TEST(FollowBallDecisions, TheBearingUsesTheCameraModelsFieldOfView) {
  using namespace fb::followball;
  FsmParams v3, v4;
  v3.half_fov = 0.417;
  v4.half_fov = 0.531;
  FsmMemory a{FsmState::walk, 0, 0}, b{FsmState::walk, 0, 0};
  FsmInputs edge{.seen = true, .x = 0.3, .y = 0, .yaw = 0, .pitch = 0.1, .bottom = false};
  EXPECT_LT(*decide(a, edge, v3).heading, *decide(b, edge, v4).heading)
      << "the wider V4 view puts the same image column further right";
}

// The step order within a tick comes from the contracts: a writer before its readers.
TEST(StepOrder, WritersStepBeforeReadersAndFloorsHold) {
  std::vector<fb::Dataflow> df{
      {"Turn", 0, {"Turn/rotation"}, {"Walk/target"}},
      {"FollowBall", 0, {"BallPerception/ball"}, {"Turn/rotation", "Head/scan"}},
      {"BallPerception", 0, {"Camera/image"}, {"BallPerception/ball"}},
      {"Head", 0, {"Head/scan"}, {"HeadYaw/velocity"}},
      {"Judge", 9, {"Turn/state"}, {"Judge/overlaps"}}};
  auto so = fb::step_orders(df);
  EXPECT_TRUE(so.cycle.empty());
  EXPECT_EQ(so.order["BallPerception"], 0);
  EXPECT_EQ(so.order["FollowBall"], 1);
  EXPECT_EQ(so.order["Turn"], 2);
  EXPECT_EQ(so.order["Head"], 2);
  EXPECT_EQ(so.order["Judge"], 9) << "a floor holds";
  // A cycle is reported, and its members keep their floors.
  df.push_back({"Echo", 0, {"Walk/target"}, {"Turn/rotation"}});
  so = fb::step_orders(df);
  EXPECT_FALSE(so.cycle.empty());
  EXPECT_EQ(so.order["Turn"], 0);
}

// A link is a read of its source: Head reads Head/pan, which nobody writes, until it is linked to
// BallPerception/x; then Head steps after BallPerception, in the same tick as its percept.
TEST(StepOrder, ALinkOrdersItsReaderAfterTheSourcesWriter) {
  std::vector<fb::Dataflow> df{{"Head", 0, {"Head/pan"}, {"HeadYaw/velocity"}},
                               {"BallPerception", 0, {"Camera/image"}, {"BallPerception/x"}}};
  EXPECT_EQ(fb::step_orders(df).order["Head"], 0);
  auto so = fb::step_orders(df, {{"Head/pan", "BallPerception/x"}});
  EXPECT_EQ(so.order["Head"], 1);
  EXPECT_EQ(so.after["Head"], std::vector<std::string>{"BallPerception"});
}

TEST(StepOrder, ParsesThePublishedContract) {
  fb::Contract c{.name = "Head", .order = 3};
  c.inputs = {{"./pan", fb::Type::float64, "a \"quoted\" doc, with ] and }", -1, 1},
              {"Head2/sweeps", fb::Type::int64, "feedback: \"feedback\":true}", 0, 0, true}};
  c.outputs = {{"HeadYaw/velocity", fb::Type::float64, "rad/s"}};
  // A doc with a tab and a control character: the old hand-written escaper let them through raw,
  // which no JSON reader takes.
  c.doc = "line\tone\x01\nline two";
  auto d = fb::parse_dataflow(fb::contract_json(c));
  ASSERT_TRUE(d);
  EXPECT_EQ(d->name, "Head");
  EXPECT_EQ(d->floor, 3);
  EXPECT_EQ(d->reads, std::vector<std::string>{"Head/pan"}) << "a feedback input orders nothing";
  EXPECT_EQ(fb::dataflow_of(c).reads, d->reads);
  EXPECT_EQ(d->writes, std::vector<std::string>{"HeadYaw/velocity"});
  EXPECT_FALSE(fb::parse_dataflow("{\"name\":\"x\"")) << "truncated";
  EXPECT_FALSE(fb::parse_dataflow("garbage"));
}

// The camera model's ground projection inverts its projection: a ball put on the ground at the
// feet, to the side and far is found where it is, with either camera.
TEST(CameraModel, GroundPointInvertsTheProjection) {
  using namespace fb::nao;
  for (bool bottom : {false, true})
    for (auto [bx, by, yaw, pitch] : std::vector<std::array<double, 4>>{
             {0.15, 0.03, 0.0, 0.45}, {0.3, -0.3, -0.8, 0.4}, {3.0, 1.0, 0.3, 0.0}}) {
      CameraModel cam = CameraModel::v4();
      Eigen::Isometry3d T = camera_pose(0, 0, 0, yaw, pitch, bottom);
      auto px = cam.project(T.inverse() * Eigen::Vector3d(bx, by, 0.0325));
      if (!px)
        continue; // behind this camera
      Eigen::Vector2d n = cam.normalized(px->x(), px->y());
      auto g = ground_point(cam, yaw, pitch, bottom, n.x(), n.y());
      ASSERT_TRUE(g);
      EXPECT_NEAR(g->x(), bx, 1e-9);
      EXPECT_NEAR(g->y(), by, 1e-9);
    }
}

// Where the cameras switch comes from the model: the top camera's nearest ground at full pitch
// (the V4's wider view sees nearer), and FollowBall hands a ball over by its ground distance.
TEST(CameraModel, TheCameraSwitchFollowsTheModelsNearestGround) {
  using namespace fb::nao;
  double v3 = nearest_ground(CameraModel::v3(), kHeadPitchMax, false);
  double v4 = nearest_ground(CameraModel::v4(), kHeadPitchMax, false);
  EXPECT_GT(v3, 0.4);
  EXPECT_LT(v3, 0.5);
  EXPECT_LT(v4, v3);
  EXPECT_LT(nearest_ground(CameraModel::v3(), kHeadPitchMax, true), 0.1) << "the feet";
  using namespace fb::followball;
  FsmParams p;
  p.to_bottom_dist = v3 + 0.15, p.to_top_dist = p.to_bottom_dist + 0.3;
  FsmMemory m{FsmState::walk};
  FsmInputs in{.seen = true, .pitch = 0.4};
  in.ground_bearing = 0.0;
  in.ground_dist = p.to_bottom_dist + 0.05;
  EXPECT_FALSE(decide(m, in, p).camera_bottom);
  in.ground_dist = p.to_bottom_dist - 0.05;
  EXPECT_EQ(decide(m, in, p).camera_bottom, std::optional<bool>(true));
  in.bottom = true;
  in.ground_dist = p.to_top_dist - 0.05;
  EXPECT_FALSE(decide(m, in, p).camera_bottom) << "hysteresis";
  in.ground_dist = p.to_top_dist + 0.05;
  EXPECT_EQ(decide(m, in, p).camera_bottom, std::optional<bool>(false));
}
