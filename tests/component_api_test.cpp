// The component API's promises (fb/component.hpp), with real processes: typed members bound to
// the contract at registration, instances under any --name, errors as values end to end.
#include "fb_test_util.hpp"

#include <nlohmann/json.hpp>

#include "fb/activation.hpp"

using namespace fb;
using namespace fbtest;
using json = nlohmann::json;

namespace {

// A process SIGTERMed and reaped at scope exit.
struct Running {
  pid_t pid = -1;
  explicit Running(pid_t p) : pid(p) {}
  Running(const Running &) = delete;
  ~Running() {
    if (pid <= 0)
      return;
    kill(pid, SIGTERM);
    if (wait_exit(pid) == -1) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
  bool alive() const { return kill(pid, 0) == 0; }
};

class ComponentApi : public ::testing::Test {
protected:
  void SetUp() override { ASSERT_TRUE(fbd.ready()); }
  std::vector<std::string> stub(const std::string &name, std::vector<std::string> extra = {}) {
    std::vector<std::string> argv{bin("fb-stub-component"), "-b", fbd.name(), "--name", name};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return argv;
  }
  bool is(const std::string &n, ComponentState s) {
    return eventually([&] {
      auto c = component(bb, n);
      return c && c->state == s;
    });
  }
  Captured fbctl(std::vector<std::string> args) {
    args.insert(args.begin(), {bin("fbctl"), "-b", fbd.name()});
    return run_capture(args);
  }
  Fbd fbd;
  Blackboard bb = fbd.attach("tester");
};

} // namespace

TEST_F(ComponentApi, AMisspeltPortOrParameterFailsRegistrationNamingIt) {
  auto port = run_capture(stub("P", {"--extra-input", "./out/stepz"}));
  EXPECT_EQ(port.rc, 1);
  EXPECT_NE(port.err.find("P: input './out/stepz' is not in the contract (its inputs: none)"),
            std::string::npos)
      << port.err;
  auto param = run_capture(stub("Q", {"--extra-param", "gian"}));
  EXPECT_EQ(param.rc, 1);
  EXPECT_NE(param.err.find("Q: parameter 'gian' is not in the contract (its parameters: gain, "
                           "mode, enabled)"),
            std::string::npos)
      << param.err;
  // A right name read as the wrong type: `mode` is an int parameter, not a double.
  auto type = run_capture(stub("R", {"--extra-param", "mode"}));
  EXPECT_EQ(type.rc, 1);
  EXPECT_NE(type.err.find("R: parameter 'mode' is read as double, the contract declares int"),
            std::string::npos)
      << type.err;
  // A name chosen at run time is checked when it registers: declared twice, or not a name.
  auto twice = run_capture(stub("S", {"--extra-output", "./out/steps"}));
  EXPECT_EQ(twice.rc, 1);
  EXPECT_NE(twice.err.find("S: output './out/steps' is declared twice"), std::string::npos)
      << twice.err;
  auto bad = run_capture(stub("T", {"--extra-output", "./out/a b"}));
  EXPECT_EQ(bad.rc, 1);
  EXPECT_NE(bad.err.find("T: output './out/a b': bad variable name 'T/out/a b': character ' '"),
            std::string::npos)
      << bad.err;
  for (const char *n : {"P", "Q", "R", "S", "T"})
    EXPECT_FALSE(component(bb, n)) << n << " must not have registered";
}

TEST_F(ComponentApi, TwoHeadsRunSideBySideUnderTheirOwnNames) {
  Running h1(spawn({bin("fb-head"), "-b", fbd.name()}));
  Running h2(spawn({bin("fb-head"), "-b", fbd.name(), "--name", "Head2"}));
  ASSERT_TRUE(is("Head", ComponentState::inactive));
  ASSERT_TRUE(is("Head2", ComponentState::inactive));
  auto yaw_rate = [&] {
    auto v = bb.get("HeadYaw/velocity");
    return v && v->seq ? std::get<double>(v->value) : 0.0;
  };
  // Head2 reads Head2/pan (not Head/pan): ball right of centre turns the neck right (< 0).
  ASSERT_TRUE(bb.set("Head/pan", -0.5));
  ASSERT_TRUE(bb.set("Head2/pan", 0.5));
  ASSERT_TRUE(activate(bb, "Head2", "op", true));
  EXPECT_TRUE(eventually([&] { return yaw_rate() < -0.1; })) << yaw_rate();
  // Both want the neck: the second is refused while the first holds it.
  auto both = fbctl({"activate", "Head"});
  EXPECT_EQ(both.rc, 3) << both.err;
  ASSERT_TRUE(deactivate(bb, "Head2", "op", true));
  ASSERT_TRUE(activate(bb, "Head", "op", true));
  EXPECT_TRUE(eventually([&] { return yaw_rate() > 0.1; })) << "Head follows Head/pan";
  auto c2 = json::parse(fbctl({"info", "Head2", "--json"}).out);
  EXPECT_NE(c2.dump().find("Head2/pan"), std::string::npos) << "its contract names its own ports";
}

TEST_F(ComponentApi, ARefusedActivationFailsWithTheComponentsMessage) {
  Running s(spawn(stub("S", {"--refuse", "no camera on this robot"})));
  ASSERT_TRUE(is("S", ComponentState::inactive));
  auto r = fbctl({"activate", "S"});
  EXPECT_EQ(r.rc, 3);
  EXPECT_NE(r.err.find("no camera on this robot"), std::string::npos) << r.err;
  EXPECT_TRUE(is("S", ComponentState::inactive));
  EXPECT_TRUE(s.alive());
}

TEST_F(ComponentApi, AThrowingStepLeavesTheProcessAliveInStateError) {
  Running s(spawn(stub("T", {"--throw-at-step", "3", "--actuators", "legs"})));
  ASSERT_TRUE(is("T", ComponentState::inactive));
  ASSERT_TRUE(activate(bb, "T", "op", true));
  ASSERT_TRUE(is("T", ComponentState::error));
  EXPECT_TRUE(s.alive());
  auto err = bb.get("T/error");
  ASSERT_TRUE(err);
  EXPECT_EQ(std::get<std::string>(err->value), "step() threw: stub: step 3 fails");
  auto c = component(bb, "T").value();
  EXPECT_TRUE(c.holders.empty()) << "released";
  auto ps = json::parse(fbctl({"ps", "--json"}).out);
  bool shown = false;
  for (auto &j : ps["components"])
    shown |= j["name"] == "T" && j["state"] == "error";
  EXPECT_TRUE(shown) << ps.dump();
  // The legs are free again, and the component can be activated again (a retry).
  ASSERT_TRUE(activate(bb, "T", "op", true));
  EXPECT_TRUE(is("T", ComponentState::active));
}

TEST_F(ComponentApi, IgnoredWriteErrorsAreCountedAndShown) {
  Running s(spawn(stub("W", {"--oversize-writes", "--hz", "50"})));
  ASSERT_TRUE(is("W", ComponentState::inactive));
  ASSERT_TRUE(activate(bb, "W", "op", true));
  EXPECT_TRUE(eventually([&] {
    auto v = bb.get("W/stats/write_errors");
    return v && v->seq && std::get<std::int64_t>(v->value) >= 3;
  }));
  auto ps = json::parse(fbctl({"ps", "--json"}).out);
  for (auto &j : ps["components"])
    if (j["name"] == "W")
      EXPECT_GE(j["stats"]["write_errors"].get<double>(), 3.0) << j.dump();
  EXPECT_NE(fbctl({"ps"}).out.find("WERR"), std::string::npos);
}
