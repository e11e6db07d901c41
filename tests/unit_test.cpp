// Pure logic, no fbd and no other process: names, image headers, the launch-file and scenario
// parsers, the bridge's patterns and topic choice, the PID. (ctest label unit.)
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "bridge.hpp"
#include "fb/blob.hpp"
#include "fb/types.hpp"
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
  auto c = launch::parse_launch("[blackboard]\nname = \"robot\"\n\n[[component]]\nname = \"Head\"\n"
                                "binary = \"fb-head\"\nfreq = 30\nparams = { kp = 2.0 }\n",
                                "t.toml");
  EXPECT_EQ(c.name, "robot");
  ASSERT_EQ(c.procs.size(), 1u);
  EXPECT_EQ(c.procs[0].name, "Head");
  EXPECT_EQ(c.procs[0].freq, 30);
  try {
    launch::parse_launch("[[component]]\nname = \"Head\"\nbinary = \"fb-head\"\nfreq = -1\n",
                         "t.toml");
    FAIL() << "freq -1 accepted";
  } catch (const launch::BadFile &b) {
    EXPECT_EQ(b.msg.rfind("t.toml:4:", 0), 0u) << b.msg;
    EXPECT_NE(b.msg.find("freq"), std::string::npos) << b.msg;
  }
  EXPECT_THROW(launch::parse_launch("[[component\n", "t.toml"), launch::BadFile);
}

TEST(Scenario, ParsesAndNamesFileLineAndKeyOnError) {
  auto s = sim::parse_scenario("ball = { x = 2.0, y = 0.5 }\nduration = 10\nseed = 7\n", "s.toml");
  EXPECT_EQ(s.world.ball[0], 2.0);
  EXPECT_EQ(s.duration, 10);
  EXPECT_EQ(s.seed, 7u);
  try {
    sim::parse_scenario("ball = { x = \"far\" }\n", "s.toml");
    FAIL() << "a string accepted as a coordinate";
  } catch (const sim::BadScenario &b) {
    EXPECT_EQ(b.msg.rfind("s.toml:1:", 0), 0u) << b.msg;
    EXPECT_NE(b.msg.find("ball.x"), std::string::npos) << b.msg;
  }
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
