// The real build/bin/fbctl against a live fbd and real component processes: every command, the
// error paths and their exit codes, and --json parsed back.
#include "fb_test_util.hpp"

#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "fb/activation.hpp"
#include "fb/log.hpp"

using json = nlohmann::json;
using namespace fb;
using namespace fbtest;

namespace {

using Out = Captured;

std::string slurp(const std::string &p) {
  return slurp_file(p);
}

Out run(const std::vector<std::string> &args) {
  std::vector<std::string> argv{bin("fbctl")};
  argv.insert(argv.end(), args.begin(), args.end());
  return run_capture(argv);
}

struct Proc {
  pid_t pid = -1;
  explicit Proc(pid_t p) : pid(p) {}
  ~Proc() {
    if (pid > 0) {
      kill(pid, SIGTERM);
      if (wait_exit(pid, std::chrono::milliseconds(5000)) == -1) {
        ADD_FAILURE() << "component " << pid << " ignored SIGTERM";
        kill(pid, SIGKILL);
        waitpid(pid, nullptr, 0);
      }
    }
  }
};

class Fbctl : public ::testing::Test {
protected:
  void SetUp() override { ASSERT_TRUE(fbd.ready()); }
  Out ctl(std::vector<std::string> args) {
    args.insert(args.begin(), {"-b", fbd.name()});
    return run(args);
  }
  void start(const std::string &name, std::vector<std::string> extra = {}) {
    std::vector<std::string> argv{bin("fb-stub-component"), "-b", fbd.name(), "--name", name};
    argv.insert(argv.end(), extra.begin(), extra.end());
    procs.push_back(std::make_unique<Proc>(spawn(argv)));
    ASSERT_TRUE(eventually([&] {
      auto c = component(bb, name);
      return c && c->state == ComponentState::inactive;
    }));
  }
  Fbd fbd;
  Blackboard bb = fbd.attach("tester");
  std::vector<std::unique_ptr<Proc>> procs;
};

} // namespace

TEST_F(Fbctl, SetGetAndTypesRoundTrip) {
  EXPECT_EQ(ctl({"set", "--declare", "BallPerception/x", "0.25"}).rc, 0);
  EXPECT_EQ(ctl({"set", "--declare", "BallPerception/n", "42"}).rc, 0);
  EXPECT_EQ(ctl({"set", "--declare", "Flag/on", "true"}).rc, 0);
  EXPECT_EQ(ctl({"set", "--declare", "Name/s", "orange ball"}).rc, 0);
  EXPECT_EQ(ctl({"set", "--declare", "V/v", "[1, 2.5, -3]"}).rc, 0);
  EXPECT_EQ(ctl({"set", "--declare", "T/forced", "7", "--type", "double"}).rc, 0);
  EXPECT_EQ(bb.get("BallPerception/n")->type, Type::int64) << "type from the value";
  EXPECT_EQ(bb.get("T/forced")->type, Type::float64) << "type from --type";
  auto g = ctl({"get", "BallPerception/x", "BallPerception/n", "Flag/on", "Name/s", "V/v"});
  EXPECT_EQ(g.rc, 0) << g.err;
  EXPECT_EQ(g.out, "0.25\n42\ntrue\norange ball\n[1,2.5,-3]\n");
  auto j = json::parse(ctl({"get", "BallPerception/x", "--json"}).out);
  EXPECT_EQ(j["value"], 0.25);
  EXPECT_EQ(j["type"], "double");
  EXPECT_EQ(j["seq"], 1);
  EXPECT_GT(j["writer_pid"].get<int>(), 0) << "the fbctl that wrote it (gone now, so no name)";
  auto l = ctl({"get", "BallPerception/x", "--long"});
  EXPECT_NE(l.out.find("double seq=1"), std::string::npos) << l.out;
  EXPECT_EQ(ctl({"set", "BallPerception/x", "0.5"}).rc, 0);
  EXPECT_EQ(std::get<double>(bb.get("BallPerception/x")->value), 0.5);
  // A blackboard string is any bytes; JSON's are UTF-8. --json shows U+FFFD where they are not
  // (a plain nlohmann dump throws there, and fbctl ended on it).
  ASSERT_TRUE(bb.set("Name/raw", std::string("a\xff"
                                             "b")));
  for (auto verb : {"get", "ls"}) {
    auto r = ctl({verb, "Name/raw", "--json"});
    EXPECT_EQ(r.rc, 0) << verb << ": " << r.err;
    EXPECT_NE(r.out.find("a\xEF\xBF\xBD"
                         "b"),
              std::string::npos)
        << verb << ": " << r.out;
  }
}

TEST_F(Fbctl, BadInputGetsOneLineTheExitCodeAndChangesNothing) {
  ASSERT_TRUE(bb.set("X/d", 1.5));
  ASSERT_TRUE(bb.set("X/i", std::int64_t(3)));
  struct Case {
    std::vector<std::string> args;
    int rc;
    std::string msg;
  } cases[] = {
      {{"set", "X/d", "abc"}, 1, "bad value 'abc' for 'X/d' (double): expected a finite number"},
      {{"set", "X/d", "1e999"}, 1, "expected a finite number"},
      {{"set", "X/i", "1.5"}, 1, "expected an integer"},
      {{"set", "X/i", "99999999999999999999"}, 1, "expected an integer"},
      {{"set", "X/d", "2", "--type", "int"}, 1, "'X/d' is double, not int"},
      {{"set", "has space/x", "1"}, 1, "bad variable name 'has space/x'"},
      {{"set", "Ünï/x", "1"}, 1, "bad variable name"},
      {{"set", "--declare", "X/s", std::string(300, 'x'), "--type", "string"},
       1,
       "at most 255 bytes"},
      {{"set", "--declare", "X/v", "[1,\"a\"]", "--type", "vector"},
       1,
       "a JSON array of at most 64 numbers"},
      {{"set", "X/d"}, 1, "VALUE"},
      {{"get", "Nope/x"}, 2, "no variable 'Nope/x'"},
      {{"frobnicate"}, 1, ""},
      {{"wacth", "X/d"}, 1, "unknown command 'wacth' (did you mean 'watch'?)"},
      {{"get", "X/dd"}, 2, "no variable 'X/dd' on blackboard"},
      {{"set", "X/ii", "4"}, 2, "(set --declare creates it) (did you mean 'X/i'?)"},
      {{"connect", "X/d", "Nope/y"}, 2, "no variable 'Nope/y'"},
      {{"disconnect", "X/d"}, 2, "not connected"},
      {{"info", "Ghost"}, 2, "unknown component 'Ghost'"},
      {{"activate", "Ghost"}, 2, "unknown component 'Ghost'"},
      {{"wait", "X/d", "--until", "~ 3", "--timeout", "1"}, 1, "bad condition '~ 3'"},
  };
  for (auto &c : cases) {
    auto r = ctl(c.args);
    EXPECT_EQ(r.rc, c.rc) << c.args[0] << " " << (c.args.size() > 1 ? c.args[1] : "") << ": "
                          << r.err;
    EXPECT_NE(r.err.find(c.msg), std::string::npos) << r.err;
    if (c.rc != 0 && r.err.rfind("fbctl: ", 0) == 0) {
      EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
    }
  }
  EXPECT_EQ(std::get<double>(bb.get("X/d")->value), 1.5);
  EXPECT_EQ(bb.get("X/d")->seq, 1u) << "nothing was written";
  EXPECT_EQ(bb.find("X/s").code(), Errc::not_found);
  auto nd = run({"-b", unique_name("none"), "ls"});
  EXPECT_EQ(nd.rc, 4);
  EXPECT_NE(nd.err.find("is fbd running?"), std::string::npos);
}

TEST_F(Fbctl, LsListsWithTypeValueAndWriterAndJson) {
  ASSERT_TRUE(bb.set("BallPerception/x", 0.1));
  ASSERT_TRUE(bb.set("BallPerception/y", -0.2));
  ASSERT_TRUE(bb.set("Head/pan", 0.0));
  auto r = ctl({"ls", "BallPerception/*"});
  EXPECT_EQ(r.rc, 0);
  EXPECT_NE(r.out.find("BallPerception/x"), std::string::npos);
  EXPECT_NE(r.out.find("tester"), std::string::npos) << "the writer";
  EXPECT_EQ(r.out.find("Head/pan"), std::string::npos) << "filtered by the glob";
  auto j = json::parse(ctl({"ls", "BallPerception/*", "--json"}).out);
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[1]["name"], "BallPerception/y");
  EXPECT_EQ(j[1]["value"], -0.2);
  auto lj = json::parse(ctl({"ls", "Head/*", "--long", "--json"}).out);
  EXPECT_TRUE(lj[0].contains("rate_hz"));
}

TEST_F(Fbctl, ConnectDisconnectAndLinks) {
  ASSERT_TRUE(bb.set("BallPerception/x", 0.5));
  ASSERT_TRUE(bb.set("Head/pan", 0.0));
  EXPECT_EQ(ctl({"connect", "BallPerception/x", "Head/pan", "--gain", "-2", "--offset", "0.1"}).rc,
            0);
  EXPECT_EQ(ctl({"get", "Head/pan"}).out, "-0.9\n");
  auto j = json::parse(ctl({"links", "--json"}).out);
  ASSERT_EQ(j.size(), 1u);
  EXPECT_EQ(j[0]["src"], "BallPerception/x");
  EXPECT_EQ(j[0]["gain"], -2.0);
  EXPECT_EQ(ctl({"connect", "Head/pan", "BallPerception/x"}).rc, 1) << "cycle";
  EXPECT_EQ(ctl({"disconnect", "Head/pan"}).rc, 0);
  EXPECT_EQ(ctl({"get", "Head/pan"}).out, "0\n");
}

TEST_F(Fbctl, WatchWaitAndHz) {
  ASSERT_TRUE(bb.set("W/x", std::int64_t(0)));
  std::thread writer([&] {
    auto h = bb.find("W/x").value();
    for (std::int64_t k = 1; k <= 400; ++k) {
      (void)bb.write(h, k);
      std::this_thread::sleep_for(std::chrono::milliseconds(5)); // a ~200 Hz source
    }
  });
  auto w = ctl({"watch", "W/x", "--count", "3", "--json"});
  EXPECT_EQ(w.rc, 0);
  std::istringstream lines(w.out);
  std::string line;
  int n = 0;
  std::int64_t prev = -1;
  while (std::getline(lines, line)) {
    auto j = json::parse(line);
    EXPECT_GT(j["value"].get<std::int64_t>(), prev);
    prev = j["value"];
    ++n;
  }
  EXPECT_EQ(n, 3);
  auto wt = ctl({"wait", "W/x", "--until", ">= 100", "--timeout", "20"});
  EXPECT_EQ(wt.rc, 0) << wt.err;
  EXPECT_GE(std::stoll(wt.out), 100);
  auto hz = ctl({"hz", "W/x", "--duration", "0.5", "--json"});
  EXPECT_EQ(hz.rc, 0) << hz.err;
  auto hj = json::parse(hz.out);
  EXPECT_GT(hj["rate_hz"].get<double>(), 20.0) << "sanity only: a ~200 Hz writer";
  EXPECT_LT(hj["rate_hz"].get<double>(), 400.0);
  writer.join();
  auto to = ctl({"wait", "W/x", "--until", "> 1000", "--timeout", "0.2"});
  EXPECT_EQ(to.rc, 5);
  EXPECT_NE(to.err.find("did not hold before the timeout"), std::string::npos);
  EXPECT_EQ(ctl({"wait", "W/x", "--until", "== 400"}).rc, 0);
}

TEST_F(Fbctl, ActivateModulateDeactivateAndTheTree) {
  start("Turn", {"--actuators", "legs"});
  start("GoStraight", {"--actuators", "legs"});
  start("P", {"--children", "Turn"});
  auto a = ctl({"activate", "P", "--freq", "20"});
  EXPECT_EQ(a.rc, 0) << a.err;
  ASSERT_TRUE(eventually([&] { return component(bb, "Turn")->state == ComponentState::active; }));
  auto ref = ctl({"activate", "GoStraight"});
  EXPECT_EQ(ref.rc, 3);
  EXPECT_NE(ref.err.find("actuator 'legs' is held by 'Turn' (active, activated by P)"),
            std::string::npos)
      << ref.err;
  auto tree = ctl({"tree"});
  EXPECT_NE(tree.out.find("fbctl (operator)\n└─ P [active, 20.0 Hz]\n   └─ Turn [active"),
            std::string::npos)
      << tree.out;
  auto tj = json::parse(ctl({"tree", "--json"}).out);
  bool turn_held_by_p = false;
  for (auto &c : tj)
    if (c["name"] == "Turn")
      turn_held_by_p = c["holders"][0]["name"] == "P";
  EXPECT_TRUE(turn_held_by_p);
  EXPECT_EQ(ctl({"modulate", "Turn", "gain=2.5", "freq=25"}).rc, 0);
  EXPECT_EQ(std::get<double>(bb.get("Turn/param/gain")->value), 2.5);
  EXPECT_EQ(component(bb, "Turn")->freq_hz, 25.0);
  auto bad = ctl({"modulate", "Turn", "gain=99"});
  EXPECT_EQ(bad.rc, 1);
  EXPECT_NE(bad.err.find("out of range [0, 10]"), std::string::npos);
  EXPECT_EQ(ctl({"modulate", "Turn", "gian=1"}).rc, 2);
  EXPECT_EQ(ctl({"modulate", "Turn", "gain"}).rc, 1);
  EXPECT_EQ(ctl({"modulate", "Turn", "mode=x"}).rc, 1);
  EXPECT_EQ(std::get<double>(bb.get("Turn/param/gain")->value), 2.5) << "unchanged by the bad ones";
  auto ps = json::parse(ctl({"ps", "--json"}).out);
  bool found = false;
  for (auto &c : ps["components"])
    if (c["name"] == "Turn") {
      found = true;
      EXPECT_EQ(c["state"], "active");
      EXPECT_EQ(c["actuators"][0], "legs");
    }
  EXPECT_TRUE(found);
  EXPECT_NE(ctl({"ps"}).out.find("Turn"), std::string::npos);
  auto info = json::parse(ctl({"info", "Turn", "--json"}).out);
  EXPECT_EQ(info["params"][0]["name"], "gain");
  EXPECT_EQ(info["params"][0]["value"], 2.5);
  EXPECT_EQ(info["params"][0]["max"], 10.0);
  EXPECT_EQ(info["contract"]["actuators"][0], "legs");
  EXPECT_NE(ctl({"info", "Turn"}).out.find("gain"), std::string::npos);
  EXPECT_EQ(ctl({"deactivate", "P"}).rc, 0);
  EXPECT_TRUE(eventually([&] { return component(bb, "Turn")->state == ComponentState::inactive; }));
  EXPECT_EQ(ctl({"activate", "GoStraight", "--period", "100"}).rc, 0);
  EXPECT_EQ(component(bb, "GoStraight")->freq_hz, 10.0);
}

// [daily-use] 4: a typo never becomes a new variable, and the operator's verbs undo only what
// the operator did unless told --force.
TEST_F(Fbctl, NoSilentWrongAction) {
  start("Turn", {"--actuators", "legs"});
  start("P", {"--children", "Turn"});
  auto typo = ctl({"set", "Turn/param/gian", "2"});
  EXPECT_EQ(typo.rc, 2) << typo.err;
  EXPECT_NE(typo.err.find("did you mean 'Turn/param/gain'?"), std::string::npos) << typo.err;
  EXPECT_FALSE(bb.find("Turn/param/gian")) << "nothing created";
  auto decl = ctl({"set", "--declare", "Turn/param/gian", "2"});
  EXPECT_EQ(decl.rc, 3) << "a component's parameters are its contract's: " << decl.err;
  EXPECT_FALSE(bb.find("Turn/param/gian"));
  EXPECT_EQ(ctl({"set", "--declare", "Notes/kp", "2"}).rc, 0) << "a new name, said so";
  auto mod = ctl({"modulate", "Turn", "gian=1"});
  EXPECT_NE(mod.err.find("did you mean 'gain'?"), std::string::npos) << mod.err;
  auto who = ctl({"info", "Trun"});
  EXPECT_NE(who.err.find("unknown component 'Trun'"), std::string::npos) << who.err;
  EXPECT_NE(who.err.find("did you mean 'Turn'?"), std::string::npos) << who.err;
  // Turn held by P (activated by fbctl) and by fbctl itself: deactivate drops fbctl's hold only.
  ASSERT_EQ(ctl({"activate", "P"}).rc, 0);
  ASSERT_TRUE(eventually([&] { return component(bb, "Turn")->state == ComponentState::active; }));
  ASSERT_EQ(ctl({"activate", "Turn"}).rc, 0);
  EXPECT_EQ(ctl({"deactivate", "Turn"}).rc, 0);
  EXPECT_EQ(component(bb, "Turn")->state, ComponentState::active) << "P still holds it";
  auto again = ctl({"deactivate", "Turn"});
  EXPECT_EQ(again.rc, 3) << again.err;
  EXPECT_NE(again.err.find("'fbctl' holds no activation of 'Turn' (held by: P; deactivate --force"),
            std::string::npos)
      << again.err;
  // A link into an active component's namespace: refused, then forced.
  ASSERT_TRUE(bb.set("Src/x", 1.0));
  ASSERT_TRUE(bb.set("Turn/bearing", 0.0));
  ASSERT_TRUE(bb.connect("Src/x", "Turn/bearing"));
  auto dis = ctl({"disconnect", "Turn/bearing"});
  EXPECT_EQ(dis.rc, 3) << dis.err;
  EXPECT_NE(dis.err.find("'Turn', which is active"), std::string::npos) << dis.err;
  EXPECT_EQ(bb.links().size(), 1u) << "the link stays";
  EXPECT_EQ(ctl({"disconnect", "--force", "Turn/bearing"}).rc, 0);
  EXPECT_TRUE(bb.links().empty());
  auto force = ctl({"deactivate", "--force", "Turn"});
  EXPECT_EQ(force.rc, 0) << force.err;
  EXPECT_NE(force.err.find("every hold dropped"), std::string::npos) << force.err;
  EXPECT_TRUE(eventually([&] { return component(bb, "Turn")->state == ComponentState::inactive; }));
}

// [daily-use] 10: the tree draws its branches, ps says its units.
TEST_F(Fbctl, TreeDrawsItsBranchesAndPsSaysItsUnits) {
  start("A");
  start("B");
  start("P", {"--children", "A,B"});
  ASSERT_EQ(ctl({"activate", "P", "--freq", "20"}).rc, 0);
  ASSERT_TRUE(eventually([&] {
    return component(bb, "A")->state == ComponentState::active &&
           component(bb, "B")->state == ComponentState::active;
  }));
  auto tree = ctl({"tree"}).out;
  EXPECT_NE(tree.find("fbctl (operator)\n└─ P [active, 20.0 Hz]\n   ├─ A [active"),
            std::string::npos)
      << tree;
  EXPECT_NE(tree.find("\n   └─ B [active"), std::string::npos) << tree;
  ASSERT_TRUE(eventually([&] { return ctl({"ps"}).out.find(" µs") != std::string::npos; }));
  auto ps = ctl({"ps"}).out;
  EXPECT_NE(ps.find("20.0 Hz"), std::string::npos) << ps;
  EXPECT_EQ(ps.find("20.0H"), std::string::npos) << "no bare unit letters: " << ps;
}

TEST_F(Fbctl, DumpAndLoadRoundTripAllOrNothing) {
  ASSERT_TRUE(bb.set("Cfg/a", 1.0));
  ASSERT_TRUE(bb.set("Cfg/b", std::string("x")));
  ASSERT_TRUE(bb.set("Cfg/c", std::vector<double>{1, 2}));
  auto d = ctl({"dump", "Cfg/*"});
  ASSERT_EQ(d.rc, 0);
  std::string file = "/tmp/" + unique_name("snap") + ".json";
  std::ofstream(file) << d.out;
  ASSERT_TRUE(bb.set("Cfg/a", 5.0));
  ASSERT_TRUE(bb.set("Cfg/b", std::string("y")));
  EXPECT_EQ(ctl({"load", file}).rc, 0);
  EXPECT_EQ(std::get<double>(bb.get("Cfg/a")->value), 1.0);
  EXPECT_EQ(std::get<std::string>(bb.get("Cfg/b")->value), "x");
  // A file with one bad entry loads nothing.
  auto j = json::parse(d.out);
  j["variables"]["Cfg/a"]["value"] = 9.0;
  j["variables"]["Cfg/b"]["type"] = "int";
  std::ofstream(file) << j.dump();
  auto bad = ctl({"load", file});
  EXPECT_EQ(bad.rc, 1);
  EXPECT_NE(bad.err.find("Cfg/b"), std::string::npos) << bad.err;
  EXPECT_EQ(std::get<double>(bb.get("Cfg/a")->value), 1.0) << "all or nothing";
  std::ofstream(file) << "{ not json";
  EXPECT_EQ(ctl({"load", file}).rc, 1);
  unlink(file.c_str());
}

TEST_F(Fbctl, DaemonAndImageOut) {
  auto j = json::parse(ctl({"daemon", "--json"}).out);
  EXPECT_EQ(j["name"], fbd.name());
  EXPECT_EQ(j["clock"], "wall");
  EXPECT_EQ(j["pools"].size(), 2u);
  auto img = bb.declare("Camera/image", Type::blob).value();
  auto l = bb.loan(img, 64 * 48 * 3).value();
  for (int i = 0; i < 64 * 48; ++i) {
    l.data()[std::size_t(3 * i)] = std::byte{0};
    l.data()[std::size_t(3 * i + 1)] = std::byte{128};
    l.data()[std::size_t(3 * i + 2)] = std::byte{255};
  }
  l.header() = {64 * 48 * 3, 64, 48, 64 * 3, PixelFormat::bgr8, 0, 0, 1};
  ASSERT_TRUE(bb.publish(std::move(l)));
  std::string png = "/tmp/" + unique_name("frame") + ".png";
  auto r = ctl({"get", "Camera/image", "--out", png});
  EXPECT_EQ(r.rc, 0) << r.err;
  std::string bytes = slurp(png);
  ASSERT_GT(bytes.size(), 8u);
  EXPECT_EQ(bytes.substr(1, 3), "PNG");
  unlink(png.c_str());
  ASSERT_TRUE(bb.set("Not/image", 1.0));
  EXPECT_EQ(ctl({"get", "Not/image", "--out", png}).rc, 1);
}

// fbctl log: every process's lines with their level and writer (a component's runtime, a
// component's own at debug where its FB_LOG_LEVEL lets them through, fbd's), filtered by writer
// and level, as JSON, followed until --count; a bad level is one line and exit 1.
TEST_F(Fbctl, LogShowsEachProcesssLinesAndFiltersThem) {
  procs.push_back(std::make_unique<Proc>(
      fb::spawn({bin("fb-stub-component"), "-b", fbd.name(), "--name", "Chatty"},
                {.env = {"FB_LOG_LEVEL=debug"}})));
  start("Quiet"); // the default level, info: its steps are not logged
  ASSERT_TRUE(eventually([&] { return component(bb, "Chatty").ok(); }));
  for (const char *c : {"Chatty", "Quiet"}) {
    ASSERT_EQ(ctl({"activate", c}).rc, 0);
    ASSERT_TRUE(eventually([&] {
      auto s = bb.get(std::string(c) + "/out/steps");
      return s && std::get<std::int64_t>(s->value) >= 3;
    }));
  }
  auto all = ctl({"log"});
  ASSERT_EQ(all.rc, 0) << all.err;
  for (const char *want : {"INFO  Chatty: active\n", "DEBUG Chatty: step 3\n",
                           "INFO  Quiet: active\n", "INFO  fbd: attached: Quiet (pid "})
    EXPECT_NE(all.out.find(want), std::string::npos) << want << " in\n" << all.out;
  EXPECT_EQ(all.out.find("DEBUG Quiet:"), std::string::npos) << all.out;
  auto some = ctl({"log", "Chat*", "--level", "info"});
  EXPECT_NE(some.out.find("INFO  Chatty: active"), std::string::npos) << some.out;
  EXPECT_EQ(some.out.find("DEBUG"), std::string::npos) << some.out;
  EXPECT_EQ(some.out.find("Quiet"), std::string::npos) << some.out;
  auto js = ctl({"log", "Quiet", "--json", "--count", "1"});
  auto j = json::parse(js.out, nullptr, false);
  ASSERT_TRUE(j.is_object()) << js.out;
  EXPECT_EQ(j["name"], "Quiet");
  EXPECT_EQ(j["level"], "info");
  EXPECT_EQ(j["text"], "active");
  EXPECT_GT(j["wall_ns"].get<std::int64_t>(), 1'600'000'000'000'000'000);
  auto bad = ctl({"log", "--level", "loud"});
  EXPECT_EQ(bad.rc, 1);
  EXPECT_EQ(bad.err, "fbctl: bad --level 'loud': expected debug, info, warn, error or fatal\n");
  Out follow;
  std::thread t([&] {
    follow = ctl({"log", "--follow", "--count", "1", "--level", "warn", "Late"});
  });
  bb.log(LogLevel::info, "not this one", "Late");
  bb.log(LogLevel::warn, "this one", "Late");
  t.join();
  EXPECT_EQ(follow.rc, 0) << follow.err;
  EXPECT_NE(follow.out.find("WARN  Late: this one\n"), std::string::npos) << follow.out;
  EXPECT_EQ(follow.out.find("not this one"), std::string::npos) << follow.out;
}

TEST(FbctlHelp, EveryLevelHasHelp) {
  for (std::vector<std::string> a : {std::vector<std::string>{"--help"},
                                     {"ls", "--help"},
                                     {"activate", "--help"},
                                     {"wait", "--help"}}) {
    auto r = run(a);
    EXPECT_EQ(r.rc, 0);
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << r.out;
  }
}
