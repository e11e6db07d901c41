// The component runtime with real processes: the activation tree, recursive release, counted
// holds, frequency modulation, actuator arbitration (and its race), crashes, restarts, launch.
#include "fb_test_util.hpp"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sched.h>

#include "fb/activation.hpp"
#include "fb/privileged.hpp"
#include "shared.hpp"

using namespace fb;
using namespace fbtest;

namespace {

// Who holds the segment's lock (diagnostics for a wedged test): "tid N (cmdline)".
std::string lock_owner(const std::string &bb_name) {
  auto s = detail::open_segment(bb_name);
  if (!s)
    return "?";
  int tid = (*s)->hdr->meta_lock.m.__data.__owner;
  std::ifstream f("/proc/" + std::to_string(tid) + "/status");
  std::string line, name = "(gone)";
  while (std::getline(f, line))
    if (line.rfind("Tgid:", 0) == 0)
      name = "process " + line.substr(5);
  return "tid " + std::to_string(tid) + " " + name;
}
std::string g_bb_name;

// A component process, SIGTERMed and reaped at scope exit.
struct Proc {
  pid_t pid = -1;
  Proc() = default;
  explicit Proc(pid_t p) : pid(p) {}
  Proc(Proc &&o) noexcept : pid(o.pid) { o.pid = -1; }
  ~Proc() {
    if (pid > 0) {
      kill(pid, SIGTERM);
      if (wait_exit(pid, std::chrono::milliseconds(5000)) == -1) {
        ADD_FAILURE() << "component " << pid << " ignored SIGTERM; lock held by "
                      << lock_owner(g_bb_name);
        kill(pid, SIGKILL);
        waitpid(pid, nullptr, 0);
      }
    }
  }
};

class Components : public ::testing::Test {
protected:
  void SetUp() override {
    ASSERT_TRUE(fbd.ready());
    g_bb_name = fbd.name();
  }
  Proc start(const std::string &name, std::vector<std::string> extra = {}) {
    std::vector<std::string> argv{bin("fb-stub-component"), "-b", fbd.name(), "--name", name};
    argv.insert(argv.end(), extra.begin(), extra.end());
    Proc p(spawn(argv));
    EXPECT_TRUE(eventually([&] {
      auto c = component(bb, name);
      return c && c->pid == p.pid && c->state == ComponentState::inactive;
    })) << name
        << " did not register";
    return p;
  }
  ComponentState state(const std::string &n) {
    auto c = component(bb, n);
    return c ? c->state : ComponentState::not_running;
  }
  bool becomes(const std::string &n, ComponentState s) {
    return eventually([&] { return state(n) == s; }, std::chrono::milliseconds(10000));
  }
  std::int64_t out(const std::string &var) {
    auto r = bb.get(var);
    return r && r->seq ? std::get<std::int64_t>(r->value) : 0;
  }
  Fbd fbd;
  Blackboard bb = fbd.attach("tester");
};

std::vector<std::string> holder_names(const ComponentInfo &c) {
  std::vector<std::string> v;
  for (auto &h : c.holders)
    v.push_back(h.name);
  std::sort(v.begin(), v.end());
  return v;
}

} // namespace

TEST_F(Components, ATreeIsBuiltAndTornDownRecursively) {
  auto a = start("A"), b = start("B"), p = start("P", {"--children", "A,B"});
  ASSERT_TRUE(activate(bb, "P", "tester", true));
  ASSERT_TRUE(becomes("A", ComponentState::active));
  ASSERT_TRUE(becomes("B", ComponentState::active));
  EXPECT_EQ(holder_names(*component(bb, "A")), std::vector<std::string>{"P"});
  EXPECT_EQ(holder_names(*component(bb, "P")), std::vector<std::string>{"tester"});
  EXPECT_FALSE(component(bb, "P")->holders[0].component) << "an operator hold";
  ASSERT_TRUE(eventually([&] { return out("A/out/steps") > 0 && out("B/out/steps") > 0; }));
  ASSERT_TRUE(deactivate(bb, "P", "tester", true));
  EXPECT_TRUE(becomes("P", ComponentState::inactive));
  EXPECT_TRUE(becomes("A", ComponentState::inactive)) << "released with its parent";
  EXPECT_TRUE(becomes("B", ComponentState::inactive));
  EXPECT_TRUE(eventually([&] { return out("A/out/deactivations") == 1; })) << "on_deactivate ran";
  EXPECT_TRUE(std::get<bool>(bb.get("A/out/stopped")->value));
  std::int64_t steps = out("A/out/steps");
  // Inactive components do not step: after P's next activation A's count moves again.
  ASSERT_TRUE(activate(bb, "P", "tester", true));
  EXPECT_TRUE(eventually([&] { return out("A/out/steps") > steps; }));
  EXPECT_EQ(out("A/out/activations"), 2);
}

TEST_F(Components, ASecondParentKeepsAChildAlive) {
  auto a = start("A"), p1 = start("P1", {"--children", "A"}), p2 = start("P2", {"--children", "A"});
  ASSERT_TRUE(activate(bb, "P1", "tester", true));
  ASSERT_TRUE(activate(bb, "P2", "tester", true));
  ASSERT_TRUE(eventually([&] { return holder_names(*component(bb, "A")).size() == 2; }));
  EXPECT_EQ(holder_names(*component(bb, "A")), (std::vector<std::string>{"P1", "P2"}));
  ASSERT_TRUE(deactivate(bb, "P1", "tester", true));
  ASSERT_TRUE(becomes("P1", ComponentState::inactive));
  EXPECT_EQ(state("A"), ComponentState::active) << "P2 still holds it";
  EXPECT_EQ(holder_names(*component(bb, "A")), std::vector<std::string>{"P2"});
  ASSERT_TRUE(deactivate(bb, "P2", "tester", true));
  EXPECT_TRUE(becomes("A", ComponentState::inactive));
}

TEST_F(Components, FrequencyModulationTakesEffectWithoutRestart) {
  auto a = start("A", {"--hz", "50"});
  ASSERT_TRUE(activate(bb, "A", "tester", true));
  auto rate_after = [&](std::int64_t steps) {
    EXPECT_TRUE(eventually([&] { return out("A/stats/steps") >= steps; },
                           std::chrono::milliseconds(20000)));
    return std::get<double>(bb.get("A/stats/rate_hz")->value);
  };
  double r50 = rate_after(110);
  EXPECT_NEAR(r50, 50.0, 5.0) << "measured over the last 100 periods";
  pid_t pid = component(bb, "A")->pid;
  ASSERT_TRUE(modulate(bb, "A", {20.0, {}}));
  std::int64_t now = out("A/stats/steps");
  double r20 = rate_after(now + 110);
  EXPECT_NEAR(r20, 20.0, 2.0);
  EXPECT_EQ(component(bb, "A")->pid, pid) << "no restart";
  EXPECT_DOUBLE_EQ(component(bb, "A")->freq_hz, 20.0);
}

TEST_F(Components, ConflictingActuatorsAreRefusedNamingTheHolder) {
  auto turn = start("Turn", {"--actuators", "legs"}),
       go = start("GoStraight", {"--actuators", "legs"});
  auto head = start("Head", {"--actuators", "head"});
  ASSERT_TRUE(activate(bb, "Turn", "tester", true));
  auto st = activate(bb, "GoStraight", "tester", true);
  EXPECT_EQ(st.code(), Errc::refused);
  EXPECT_NE(st.message().find("actuator 'legs' is held by 'Turn'"), std::string::npos)
      << st.message();
  EXPECT_NE(st.message().find("activated by tester"), std::string::npos) << st.message();
  EXPECT_EQ(state("GoStraight"), ComponentState::inactive) << "nothing changed";
  EXPECT_TRUE(activate(bb, "Head", "tester", true)) << "other actuators are free";
  ASSERT_TRUE(eventually([&] { return out("Turn/out/steps") > 0; })) << "Turn is walking";
  // Once Turn is off (its on_deactivate done), legs are free.
  ASSERT_TRUE(deactivate(bb, "Turn", "tester", true));
  EXPECT_TRUE(activate(bb, "GoStraight", "tester", true));
  EXPECT_EQ(state("Turn"), ComponentState::inactive) << "activate waited for Turn to finish";
  EXPECT_TRUE(std::get<bool>(bb.get("Turn/out/stopped")->value)) << "Turn stopped the walk first";
}

TEST_F(Components, TwoProcessesRacingForLegsExactlyOneWins) {
  auto turn = start("Turn", {"--actuators", "legs"}),
       go = start("GoStraight", {"--actuators", "legs"});
  ASSERT_TRUE(bb.declare("Race/go", Type::int64));
  for (int round = 1; round <= 10; ++round) {
    std::vector<pid_t> kids;
    for (const char *who : {"Turn", "GoStraight"})
      kids.push_back(fork_child([&, who] {
        auto b = fbd.attach("racer");
        if (!b.wait_for_change("Race/go", std::uint64_t(round - 1), after(20s)))
          return 9;
        auto st = activate(b, who, "racer", true);
        return st.ok() ? 0 : st.code() == Errc::refused ? 1 : 8;
      }));
    ASSERT_TRUE(bb.set("Race/go", std::int64_t(round)));
    int wins = 0, refusals = 0;
    for (pid_t k : kids) {
      int rc = exit_code(wait_exit(k));
      wins += rc == 0;
      refusals += rc == 1;
    }
    EXPECT_EQ(wins, 1) << "round " << round;
    EXPECT_EQ(refusals, 1) << "round " << round;
    int active =
        (state("Turn") == ComponentState::active) + (state("GoStraight") == ComponentState::active);
    EXPECT_EQ(active, 1);
    ASSERT_TRUE(deactivate(bb, "Turn", "x", true));
    ASSERT_TRUE(deactivate(bb, "GoStraight", "x", true));
    ASSERT_TRUE(becomes("Turn", ComponentState::inactive));
    ASSERT_TRUE(becomes("GoStraight", ComponentState::inactive));
  }
}

TEST_F(Components, AParentCrashReleasesItsSubtree) {
  auto a = start("A", {"--actuators", "legs"}), p = start("P", {"--children", "A"});
  ASSERT_TRUE(activate(bb, "P", "tester", true));
  ASSERT_TRUE(becomes("A", ComponentState::active));
  ASSERT_TRUE(eventually([&] { return out("A/out/steps") > 0; })) << "A is running";
  kill(p.pid, SIGKILL);
  wait_exit(p.pid);
  p.pid = -1;
  EXPECT_TRUE(becomes("P", ComponentState::crashed));
  EXPECT_TRUE(becomes("A", ComponentState::inactive)) << "released with its dead parent";
  EXPECT_TRUE(eventually([&] {
    auto v = bb.get("A/out/stopped");
    return v && v->seq && std::get<bool>(v->value);
  }));
  auto pc = component(bb, "P").value();
  ASSERT_EQ(pc.previous.size(), 1u);
  EXPECT_EQ(pc.previous[0].name, "tester") << "kept for a restart to restore";
}

TEST_F(Components, AChildCrashIsSeenAndFreesItsActuators) {
  auto a = start("A", {"--actuators", "legs"}), b = start("B", {"--actuators", "legs"});
  auto p = start("P", {"--children", "A"});
  ASSERT_TRUE(activate(bb, "P", "tester", true));
  ASSERT_TRUE(becomes("A", ComponentState::active));
  kill(a.pid, SIGKILL);
  wait_exit(a.pid);
  a.pid = -1;
  EXPECT_TRUE(becomes("A", ComponentState::crashed)) << "what its parent sees";
  EXPECT_EQ(state("P"), ComponentState::active) << "the parent lives on";
  EXPECT_TRUE(activate(bb, "B", "tester", true)) << "legs were released";
  EXPECT_EQ(activate(bb, "A", "tester", true).code(), Errc::not_found)
      << "crashed: nothing to activate";
  EXPECT_TRUE(eventually([&] {
    auto d = bb.get("sys/procs/last_death");
    return d && to_string(d->value).find("components=1") != std::string::npos;
  }));
}

TEST_F(Components, BadRequestsAreErrorsAndChangeNothing) {
  auto a = start("A");
  EXPECT_EQ(activate(bb, "Nobody", "tester", true).code(), Errc::not_found);
  EXPECT_NE(activate(bb, "Nobody", "tester", true).message().find("unknown component 'Nobody'"),
            std::string::npos);
  auto st = activate(bb, "A", "tester", true, {0, {{"gain", 11.0}}});
  EXPECT_EQ(st.code(), Errc::invalid_argument);
  EXPECT_NE(st.message().find("A/gain = 11 is out of range [0, 10]"), std::string::npos)
      << st.message();
  EXPECT_EQ(state("A"), ComponentState::inactive) << "a refused activation activates nothing";
  EXPECT_EQ(modulate(bb, "A", {0, {{"gain", std::string("high")}}}).code(), Errc::type_mismatch);
  EXPECT_EQ(modulate(bb, "A", {0, {{"enabled", 2.5}}}).code(), Errc::type_mismatch);
  EXPECT_EQ(modulate(bb, "A", {0, {{"mode", 1.5}}}).code(), Errc::type_mismatch);
  auto unk = modulate(bb, "A", {0, {{"gian", 1.0}}});
  EXPECT_EQ(unk.code(), Errc::not_found);
  EXPECT_NE(unk.message().find("(it has: gain, mode, enabled)"), std::string::npos)
      << unk.message();
  EXPECT_EQ(modulate(bb, "A", {-5, {}}).code(), Errc::invalid_argument);
  EXPECT_EQ(modulate(bb, "A", {0, {{"gain", 2.0}, {"mode", 9.0}}}).code(), Errc::invalid_argument);
  EXPECT_DOUBLE_EQ(std::get<double>(bb.get("A/param/gain")->value), 1.0) << "nothing was written";
  EXPECT_DOUBLE_EQ(std::get<double>(bb.get("A/freq")->value), 10.0);
  EXPECT_EQ(activate(bb, "A", "NotAComponent", false).code(), Errc::invalid_argument);
  EXPECT_EQ(deactivate(bb, "A", "Stranger", false).code(), Errc::not_found);
}

TEST_F(Components, ParametersAreModulatedAtRuntime) {
  auto a = start("A", {"--hz", "50"});
  ASSERT_TRUE(activate(bb, "A", "tester", true, {0, {{"gain", 2.5}}}));
  EXPECT_TRUE(eventually([&] {
    auto g = bb.get("A/out/gain_seen");
    return g && g->seq && std::get<double>(g->value) == 2.5;
  }));
  ASSERT_TRUE(modulate(bb, "A", {0, {{"gain", std::int64_t(7)}}}));
  EXPECT_TRUE(
      eventually([&] { return std::get<double>(bb.get("A/out/gain_seen")->value) == 7.0; }));
}

TEST_F(Components, TheContractIsPublishedOnTheBlackboard) {
  auto a = start("A", {"--actuators", "legs"});
  auto h = bb.find("A/contract").value();
  auto v = bb.view(h).value();
  std::string js(reinterpret_cast<const char *>(v.data().data()), v.data().size());
  auto c = nlohmann::json::parse(js, nullptr, false);
  ASSERT_TRUE(c.is_object()) << js;
  EXPECT_EQ(js.rfind("{\"name\":\"A\",", 0), 0u) << "the name first, for a person reading it";
  EXPECT_EQ(c["actuators"], nlohmann::json::parse("[\"legs\"]")) << js;
  EXPECT_EQ(c["params"][0], nlohmann::json::parse(R"({"name":"gain","type":"double","default":1,
                                                  "min":0,"max":10,"doc":"a gain"})"))
      << js;
  EXPECT_EQ(c["outputs"][0]["name"], "A/out/steps") << js;
  EXPECT_EQ(component(bb, "A")->params.size(), 3u);
}

TEST_F(Components, ASecondProcessCannotTakeARunningName) {
  auto a = start("A");
  pid_t dup = spawn({bin("fb-stub-component"), "-b", fbd.name(), "--name", "A"});
  EXPECT_EQ(exit_code(wait_exit(dup)), 3);
  EXPECT_EQ(component(bb, "A")->pid, a.pid);
}

TEST(ComponentsLockstep, ComponentsStepOnSimulatedTime) {
  Fbd fbd({"--clock", "external"});
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("sim");
  Proc a(spawn({bin("fb-stub-component"), "-b", fbd.name(), "--name", "A", "--hz", "10"}));
  Proc b(spawn({bin("fb-stub-component"), "-b", fbd.name(), "--name", "B", "--hz", "5"}));
  ASSERT_TRUE(eventually([&] {
    auto x = component(bb, "A"), y = component(bb, "B");
    return x && y && x->state == ComponentState::inactive && y->state == ComponentState::inactive;
  }));
  ASSERT_TRUE(activate(bb, "A", "sim", true));
  ASSERT_TRUE(activate(bb, "B", "sim", true));
  // The runtime subscribes on activation; its first tick is due at once.
  ASSERT_TRUE(eventually([&] { return bb.next_due_ns() != UINT64_MAX; }));
  ASSERT_TRUE(eventually([&] { return bb.daemon_info().subscriptions >= 2; }));
  for (int step = 0; step <= 20; ++step)
    ASSERT_TRUE(Privileged::step_clock_to(bb, std::uint64_t(step) * 50'000'000, after(20s)))
        << step;
  // 0..1 s of sim time: A at 10 Hz steps at 0, 0.1, ..., 1.0; B at 5 Hz at 0, 0.2, ..., 1.0.
  EXPECT_EQ(std::get<std::int64_t>(bb.get("A/out/steps")->value), 11);
  EXPECT_EQ(std::get<std::int64_t>(bb.get("B/out/steps")->value), 6);
}

// fb-launch's blackboard, attached once fbd is up, until component comp is in state st.
bool reaches(std::optional<Blackboard> &bb, const std::string &name, const char *comp,
             ComponentState st) {
  return eventually([&] {
    if (!bb) {
      auto r = Blackboard::attach(name, "watcher");
      if (r)
        bb.emplace(std::move(*r));
    }
    auto c = bb ? component(*bb, comp) : Result<ComponentInfo>(Errc::not_found, "");
    return c && c->state == st;
  });
}

TEST(Launch, StartsActivatesRestartsAndStopsEverything) {
  std::string name = unique_name("launch");
  std::string file = "/tmp/" + name + ".toml";
  {
    std::ofstream f(file);
    f << "activate = [\"P\"]\n[blackboard]\ncapacity = 256\n"
         "[[component]]\nname = \"A\"\nbinary = \"fb-stub-component\"\nrestart = \"on-crash\"\n"
         "freq = 40\nparams = { gain = 3.5 }\n"
         "[[component]]\nname = \"P\"\nbinary = \"fb-stub-component\"\nargs = [\"--children\", "
         "\"A\"]\n";
  }
  pid_t launcher = spawn({bin("fb-launch"), file, "--name", name});
  std::optional<Blackboard> bb;
  ASSERT_TRUE(reaches(bb, name, "A", ComponentState::active));
  EXPECT_DOUBLE_EQ(std::get<double>(bb->get("A/param/gain")->value), 3.5);
  EXPECT_DOUBLE_EQ(component(*bb, "A")->freq_hz, 40.0);
  pid_t first = component(*bb, "A")->pid;
  kill(first, SIGKILL);
  EXPECT_TRUE(eventually([&] {
    auto c = component(*bb, "A");
    return c && c->pid != first && c->state == ComponentState::active;
  })) << "restarted and re-activated for P";
  EXPECT_EQ(holder_names(*component(*bb, "A")), std::vector<std::string>{"P"});
  kill(launcher, SIGTERM);
  EXPECT_EQ(exit_code(wait_exit(launcher)), 0);
  EXPECT_EQ(Blackboard::attach(name).code(), Errc::no_daemon) << "fbd stopped too";
  unlink(file.c_str());
}

TEST(Launch, AMalformedFileNamesLineAndKeyAndStartsNothing) {
  std::string name = unique_name("badlaunch");
  struct Case {
    std::string body, expect;
  } cases[] = {
      {"[[component]]\nname = \"A\"\nbinary = \"fb-stub-component\"\nfreq = -3\n",
       ":4: key 'component[0].freq': expected a number of Hz in (0, 1000]"},
      {"[[component]]\nname = \"A\"\n", ": missing key 'component[0].binary'"},
      {"[blackboard]\nclock = \"sundial\"\n", ":2: key 'blackboard.clock'"},
      {"[[component]]\nname = \"A\"\nbinary = \"fb-stub-component\"\nfrequency = 3\n",
       ":4: unknown key 'component[0].frequency'"},
      {"activate = [\"Ghost\"]\n", ":1: key 'activate': expected names of [[component]] entries"},
      {"[[component]]\nname = \"A\"\nbinary = \"no-such-binary\"\n", "not found or not executable"},
      {"this is = = not toml\n", ":1:"},
      {"[[component]]\nname = \"A\"\nbinary = \"fb-stub-component\"\ncpus = [0, -1]\n",
       ":4: key 'component[0].cpus': expected an array of CPU numbers in [0, 1023]"},
      {"[[process]]\nname = \"p\"\nbinary = \"fb-stub-component\"\npriority = 100\n",
       ":4: key 'process[0].priority': expected a SCHED_FIFO priority, an integer in [1, 99]"},
  };
  for (auto &c : cases) {
    std::string file = "/tmp/" + name + ".toml";
    {
      std::ofstream f(file);
      f << c.body;
    }
    char errp[] = "/tmp/fbtest_launch_XXXXXX";
    int fd = mkstemp(errp);
    pid_t p = spawn({bin("fb-launch"), file, "--name", name}, fd);
    EXPECT_EQ(exit_code(wait_exit(p)), 1) << c.body;
    close(fd);
    std::ifstream e(errp);
    std::string err((std::istreambuf_iterator<char>(e)), std::istreambuf_iterator<char>());
    unlink(errp);
    EXPECT_NE(err.find(c.expect), std::string::npos) << err;
    EXPECT_EQ(Blackboard::attach(name).code(), Errc::no_daemon) << "nothing started";
    EXPECT_NE(access(("/dev/shm/fb." + name).c_str(), F_OK), 0);
    unlink(file.c_str());
  }
}

// cpus and priority in a launch file: applied to the process where the user has the right (root
// here: CPU 0 only, SCHED_FIFO 10); without it, one line says so and the process runs as usual.
TEST(Launch, CpusAndPriorityArePlacedWhereAllowed) {
  std::string name = unique_name("place");
  std::string file = "/tmp/" + name + ".toml";
  {
    std::ofstream f(file);
    f << "[[component]]\nname = \"A\"\nbinary = \"fb-stub-component\"\ncpus = [0]\n"
         "priority = 10\n";
  }
  char errp[] = "/tmp/fbtest_place_XXXXXX";
  int fd = mkstemp(errp);
  pid_t launcher = spawn({bin("fb-launch"), file, "--name", name}, fd);
  std::optional<Blackboard> bb;
  ASSERT_TRUE(reaches(bb, name, "A", ComponentState::inactive));
  pid_t a = component(*bb, "A")->pid;
  cpu_set_t set;
  ASSERT_EQ(sched_getaffinity(a, sizeof set, &set), 0);
  sched_param sp{};
  ASSERT_EQ(sched_getparam(a, &sp), 0);
  std::ifstream e(errp);
  std::string err((std::istreambuf_iterator<char>(e)), std::istreambuf_iterator<char>());
  if (geteuid() == 0) {
    EXPECT_EQ(CPU_COUNT(&set), 1);
    EXPECT_TRUE(CPU_ISSET(0, &set));
    EXPECT_EQ(sched_getscheduler(a), SCHED_FIFO);
    EXPECT_EQ(sp.sched_priority, 10);
  } else {
    EXPECT_NE(err.find("SCHED_FIFO priority 10 not applied"), std::string::npos) << err;
    EXPECT_EQ(sched_getscheduler(a), SCHED_OTHER);
  }
  kill(launcher, SIGTERM);
  EXPECT_EQ(exit_code(wait_exit(launcher)), 0);
  close(fd);
  unlink(errp);
  unlink(file.c_str());
}
