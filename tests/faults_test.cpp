// [faults]: every failure ends safe, with real processes. fbd killed or stopped under active
// components and long-running fbctl verbs; a killed or frozen actuator holder; writes to a held
// actuator's commands; fb-launch on a live name and killed with -9; restarts that back off.
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <sys/stat.h>

#include "fb/activation.hpp"
#include "fb_test_util.hpp"

using namespace fbtest;
using namespace fb;

namespace {

// A long-running process whose stderr goes to a file, for the one line it must print.
struct Proc {
  pid_t pid = -1;
  std::string err_path;
  Proc(const std::vector<std::string> &argv) {
    err_path = "/tmp/" + unique_name("err") + ".txt";
    int fd = open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    pid = spawn(argv, fd);
    close(fd);
  }
  ~Proc() {
    if (pid > 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
    unlink(err_path.c_str());
  }
  // Exit code once it exits within the limit, -1 if it still runs, -2 if killed by a signal.
  int exit_within(std::chrono::milliseconds limit) {
    int st = wait_exit(pid, limit);
    if (st == -1)
      return -1;
    pid = -1;
    return WIFEXITED(st) ? WEXITSTATUS(st) : -2;
  }
  std::string err() const { return slurp_file(err_path); }
};

bool alive(pid_t p) {
  return kill(p, 0) == 0;
}

// kill -9 of fbd leaves its segment behind for the next fbd to replace: the tests remove it.
std::vector<double> vec(Blackboard &bb, const char *n) {
  auto s = bb.get(n);
  return s && s->seq ? std::get<std::vector<double>>(s->value) : std::vector<double>{};
}

bool component_is(Blackboard &bb, const std::string &n, ComponentState st) {
  auto c = component(bb, n);
  return c && c->state == st;
}

// Everything that waits on a blackboard: an active wall-clock component, a watch of one and of
// two variables, a wait on a name nobody declared, tree --watch.
struct Waiters {
  std::vector<std::unique_ptr<Proc>> ps;
  explicit Waiters(const std::string &bb) {
    ps.push_back(std::make_unique<Proc>(
        std::vector<std::string>{bin("fb-stub-component"), "-b", bb, "--name", "C", "--hz", "50"}));
    auto b = Blackboard::attach(bb, "setup").value();
    EXPECT_TRUE(eventually([&] { return component_is(b, "C", ComponentState::inactive); }));
    EXPECT_TRUE(activate(b, "C", "tester", true));
    EXPECT_TRUE(b.set("W/one", 1.0));
    EXPECT_TRUE(b.set("W/two", 2.0));
    for (auto args :
         std::vector<std::vector<std::string>>{{"watch", "W/one"},
                                               {"watch", "W/one", "W/two"},
                                               {"wait", "W/never_declared", "--until", "changed"},
                                               {"tree", "--watch"}}) {
      std::vector<std::string> argv{bin("fbctl"), "-b", bb};
      argv.insert(argv.end(), args.begin(), args.end());
      ps.push_back(std::make_unique<Proc>(argv));
    }
    // Each fbctl is attached once it is in the process table of the blackboard.
    EXPECT_TRUE(eventually([&] {
      int n = 0;
      for (auto &p : b.processes())
        n += p.name == "fbctl" && p.state == "alive";
      return n == 4;
    })) << "the four fbctl are attached";
  }
};

} // namespace

// A component and a wait end (exit 4, one line); the monitors (watch, tree --watch) say so and
// wait for an fbd of the name to come back ([daily-use] 7).
TEST(Faults, KillingFbdEndsEveryWaiterWithStatus4AndOneLine) {
  Fbd fbd;
  RemoveSegment rm{fbd.name()};
  ASSERT_TRUE(fbd.ready());
  Waiters w(fbd.name());
  const pid_t dead = fbd.pid();
  fbd.stop(SIGKILL);
  const std::string want =
      "blackboard '" + fbd.name() + "' is gone: fbd (pid " + std::to_string(dead) + ") died";
  for (std::size_t i : {0u, 3u}) { // the component, the wait
    EXPECT_EQ(w.ps[i]->exit_within(1s), 4) << w.ps[i]->err();
    EXPECT_NE(w.ps[i]->err().find(want), std::string::npos) << w.ps[i]->err();
  }
  for (std::size_t i : {1u, 2u, 4u}) { // the watches and tree --watch
    EXPECT_TRUE(eventually([&] {
      return w.ps[i]->err().find(want + "; waiting for an fbd of") != std::string::npos;
    })) << w.ps[i]->err();
    EXPECT_EQ(w.ps[i]->exit_within(0ms), -1) << "a monitor waits: " << w.ps[i]->err();
  }
  EXPECT_NE(w.ps[0]->err().find(" ERROR C: blackboard"), std::string::npos)
      << "the component names itself, at level error: " << w.ps[0]->err();
}

TEST(Faults, SigtermToFbdWakesEveryKindOfWaiter) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  Waiters w(fbd.name());
  fbd.stop(SIGTERM);
  for (std::size_t i : {0u, 3u}) {
    EXPECT_EQ(w.ps[i]->exit_within(1s), 4) << w.ps[i]->err();
    EXPECT_NE(w.ps[i]->err().find("is gone: fbd"), std::string::npos) << w.ps[i]->err();
  }
  for (std::size_t i : {1u, 2u, 4u})
    EXPECT_TRUE(eventually([&] {
      return w.ps[i]->err().find("is gone: fbd") != std::string::npos;
    })) << w.ps[i]->err();
}

// [daily-use] 7: fbctl watch outlives a restart of fbd: it says fbd went and came back, and shows
// the new blackboard's writes of the name.
TEST(Faults, AWatchCarriesOnAcrossAnFbdRestart) {
  const std::string name = unique_name("bb");
  auto fbd = std::make_unique<Fbd>(std::vector<std::string>{}, name);
  ASSERT_TRUE(fbd->ready());
  ASSERT_TRUE(fbd->attach().set("W/x", 1.0));
  Proc watch(
      {"/bin/sh", "-c", "exec \"$0\" \"$@\" 1>&2", bin("fbctl"), "-b", name, "watch", "W/x"});
  ASSERT_TRUE(eventually([&] { return watch.err().find("W/x = 1") != std::string::npos; }));
  fbd.reset(); // SIGTERM: fbd removes its segment
  ASSERT_TRUE(
      eventually([&] { return watch.err().find("waiting for an fbd") != std::string::npos; }));
  fbd = std::make_unique<Fbd>(std::vector<std::string>{}, name);
  ASSERT_TRUE(fbd->ready());
  auto bb = fbd->attach();
  ASSERT_TRUE(eventually([&] { return watch.err().find("is back") != std::string::npos; }, 5s))
      << watch.err();
  ASSERT_TRUE(bb.set("W/x", 7.0));
  EXPECT_TRUE(eventually([&] { return watch.err().find("W/x = 7") != std::string::npos; }, 5s))
      << watch.err();
  EXPECT_EQ(watch.exit_within(0ms), -1) << watch.err();
}

TEST(Faults, EveryCallOfADeadAttachmentFails) {
  Fbd fbd;
  RemoveSegment rm{fbd.name()};
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach();
  auto x = bb.declare("X/x", Type::float64).value();
  ASSERT_TRUE(bb.alive());
  fbd.stop(SIGKILL);
  ASSERT_TRUE(eventually([&] { return !bb.alive().ok(); }, 1s)) << "the watcher saw fbd die";
  EXPECT_EQ(bb.write(x, 1.0).code(), Errc::no_daemon);
  EXPECT_EQ(bb.read(x).code(), Errc::no_daemon);
  EXPECT_EQ(bb.declare("X/y", Type::int64).code(), Errc::no_daemon);
  EXPECT_EQ(bb.find("X/x").code(), Errc::no_daemon);
  EXPECT_EQ(bb.wait_for_change("X/x", 0, after(5s)).code(), Errc::no_daemon);
  EXPECT_EQ(component(bb, "C").code(), Errc::no_daemon);
}

TEST(Faults, ReattachRegistersAfreshOnANewFbd) {
  std::string name = unique_name("bb");
  RemoveSegment rm{name};
  auto fbd = std::make_unique<Fbd>(std::vector<std::string>{}, name);
  ASSERT_TRUE(fbd->ready());
  Proc c({bin("fb-stub-component"), "-b", name, "--name", "C", "--reattach"});
  {
    auto bb = fbd->attach();
    ASSERT_TRUE(eventually([&] { return component_is(bb, "C", ComponentState::inactive); }));
    ASSERT_TRUE(activate(bb, "C", "tester", true));
  }
  fbd->stop(SIGKILL);
  fbd.reset();
  EXPECT_EQ(c.exit_within(300ms), -1) << "still running, waiting: " << c.err();
  Fbd again({}, name);
  ASSERT_TRUE(again.ready());
  auto bb = again.attach();
  EXPECT_TRUE(eventually([&] { return component_is(bb, "C", ComponentState::inactive); }))
      << "registered on the new blackboard, inactive: " << c.err();
  EXPECT_NE(c.err().find("waiting for a new fbd"), std::string::npos) << c.err();
  EXPECT_TRUE(activate(bb, "C", "tester", true)) << "and usable there";
}

// The actuator's commands belong to its holder; an operator can override, and it is logged.
TEST(Faults, OnlyTheHolderWritesAnActuatorsCommands) {
  std::string log = "/tmp/" + unique_name("fbd") + ".log";
  int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::string name = unique_name("bb");
  pid_t fbd = spawn({bin("fbd"), "--name", name}, fd);
  close(fd);
  ASSERT_TRUE(eventually([&] { return Blackboard::attach(name, "probe").ok(); }));
  auto bb = Blackboard::attach(name, "tester").value();
  Proc go({bin("fb-gostraight"), "-b", name});
  ASSERT_TRUE(eventually([&] { return component_is(bb, "GoStraight", ComponentState::inactive); }));
  ASSERT_TRUE(bb.set("Walk/target", std::vector<double>{0.3, 0, 0})) << "nobody holds legs yet";
  ASSERT_TRUE(activate(bb, "GoStraight", "tester", true));
  auto st = bb.set("Walk/target", std::vector<double>{1, 0, 0});
  EXPECT_EQ(st.code(), Errc::refused);
  EXPECT_NE(st.message().find("held by 'GoStraight'"), std::string::npos) << st.message();
  auto cli = run_capture({bin("fbctl"), "-b", name, "set", "Walk/target", "[1,0,0]"});
  EXPECT_EQ(cli.rc, 3) << cli.err;
  EXPECT_NE(cli.err.find("actuator 'legs'"), std::string::npos) << cli.err;
  cli = run_capture({bin("fbctl"), "-b", name, "set", "--force", "Walk/target", "[0.1,0,0]"});
  EXPECT_EQ(cli.rc, 0) << cli.err;
  EXPECT_TRUE(eventually([&] {
    return slurp_file(log).find("operator override of actuator 'legs'") != std::string::npos;
  })) << slurp_file(log);
  ASSERT_TRUE(deactivate(bb, "GoStraight", "tester", true));
  EXPECT_TRUE(eventually([&] { return component_is(bb, "GoStraight", ComponentState::inactive); }));
  EXPECT_EQ(vec(bb, "Walk/target"), (std::vector<double>{0, 0, 0})) << "deactivated: safe value";
  EXPECT_TRUE(bb.set("Walk/target", std::vector<double>{0.2, 0, 0})) << "free again";
  kill(fbd, SIGTERM);
  waitpid(fbd, nullptr, 0);
  unlink(log.c_str());
}

// kill -9 of GoStraight while walking: fbd writes the safe value within 100 ms, the robot stops.
TEST(Faults, KilledWalkerLeavesTheRobotStopped) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("tester");
  Proc sim({bin("fb-sim"), "-b", fbd.name(), "--realtime", "--no-camera", "--duration", "60",
            "--command-timeout", "60"}); // the backend's own timeout must not be what stops it
  Proc go({bin("fb-gostraight"), "-b", fbd.name()});
  ASSERT_TRUE(eventually([&] { return component_is(bb, "GoStraight", ComponentState::inactive); }));
  ASSERT_TRUE(bb.set("GoStraight/translation", 1.0));
  ASSERT_TRUE(activate(bb, "GoStraight", "tester", true));
  ASSERT_TRUE(eventually([&] {
    auto v = vec(bb, "Walk/target");
    return !v.empty() && v[0] > 0.5;
  }));
  ASSERT_TRUE(eventually([&] {
    auto r = vec(bb, "sim/robot");
    return !r.empty() && r[0] > 0.02;
  })) << "walking";
  const std::uint64_t t_kill = bb.now_ns();
  kill(go.pid, SIGKILL);
  ASSERT_TRUE(eventually(
      [&] {
        return vec(bb, "Walk/target") == std::vector<double>{0, 0, 0};
      },
      2s));
  auto s = bb.get("Walk/target").value();
  EXPECT_LT(double(s.stamp_ns - t_kill) / 1e6, 100.0) << "safe value written within 100 ms";
  EXPECT_EQ(s.writer, "fbd");
  // Stopped: the torso no longer moves (the walk decelerates at 0.4 m/s^2: < 0.5 s).
  double x0 = -1;
  EXPECT_TRUE(eventually(
      [&] {
        auto r = vec(bb, "sim/robot");
        bool still = std::abs(r[0] - x0) < 1e-5;
        x0 = r[0];
        std::this_thread::sleep_for(100ms); // the interval the position is compared over
        return still;
      },
      3s))
      << "the simulated robot stopped";
}

// SIGSTOP of Head: hung within its timeout (3 periods + 100 ms = 400 ms at 10 Hz), neck stopped;
// SIGCONT: it recovers and gets its actuator back.
TEST(Faults, FrozenHeadIsHungAndItsNeckStops) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("tester");
  Proc head({bin("fb-head"), "-b", fbd.name()});
  ASSERT_TRUE(eventually([&] { return component_is(bb, "Head", ComponentState::inactive); }));
  ASSERT_TRUE(bb.set("Head/pan", 0.5));
  ASSERT_TRUE(activate(bb, "Head", "tester", true));
  ASSERT_TRUE(eventually([&] {
    auto v = bb.get("HeadYaw/velocity");
    return v && v->seq && std::get<double>(v->value) != 0;
  })) << "the neck turns";
  auto t0 = std::chrono::steady_clock::now();
  kill(head.pid, SIGSTOP);
  ASSERT_TRUE(eventually(
      [&] {
        auto c = component(bb, "Head");
        return c && c->hung;
      },
      2s));
  double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  // Its timeout runs from its last step, up to 100 ms before the SIGSTOP; fbd looks every 10 ms.
  EXPECT_LT(ms, 400 + 200) << "within its timeout (+ fbd's check and scheduling under load)";
  EXPECT_EQ(std::get<double>(bb.get("HeadYaw/velocity")->value), 0.0);
  EXPECT_EQ(std::get<double>(bb.get("HeadPitch/velocity")->value), 0.0);
  auto ps = run_capture({bin("fbctl"), "-b", fbd.name(), "ps"});
  EXPECT_NE(ps.out.find("hung"), std::string::npos) << ps.out;
  EXPECT_TRUE(bb.set("HeadYaw/velocity", 0.0)) << "released: free for others";
  kill(head.pid, SIGCONT);
  EXPECT_TRUE(eventually(
      [&] {
        auto c = component(bb, "Head");
        return c && !c->hung;
      },
      3s));
  EXPECT_TRUE(eventually([&] { return bb.set("HeadYaw/velocity", 0.0).code() == Errc::refused; }))
      << "recovered: the actuator is its own again";
}

// A component that cannot honour an activation makes it fail with its own message.
TEST(Faults, ActivationFailsWhenTheComponentCannotStep) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("tester");
  Proc c({bin("fb-stub-component"), "-b", fbd.name(), "--name", "C"});
  ASSERT_TRUE(eventually([&] { return component_is(bb, "C", ComponentState::inactive); }));
  auto h = bb.declare("Fill/x", Type::float64).value();
  std::vector<Subscription> subs;
  for (;;) {
    auto s = bb.subscribe(h);
    if (!s)
      break;
    subs.push_back(std::move(*s));
  }
  auto r = run_capture({bin("fbctl"), "-b", fbd.name(), "activate", "C"});
  EXPECT_EQ(r.rc, 3) << r.err;
  EXPECT_NE(r.err.find("refused the activation"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("subscriptions are in use"), std::string::npos) << r.err;
  EXPECT_TRUE(component_is(bb, "C", ComponentState::inactive));
  EXPECT_TRUE(alive(c.pid)) << "it stays available";
  subs.clear();
  EXPECT_TRUE(activate(bb, "C", "tester", true)) << "and runs once it can";
}

namespace {
std::string launch_file(const std::string &body) {
  std::string f = "/tmp/" + unique_name("launch") + ".toml";
  std::ofstream(f) << body;
  return f;
}
} // namespace

TEST(Faults, LaunchRefusesALiveFbdAndWithAttachLeavesTheRestAlone) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("tester");
  Proc op({bin("fb-stub-component"), "-b", fbd.name(), "--name", "Op"});
  ASSERT_TRUE(eventually([&] { return component_is(bb, "Op", ComponentState::inactive); }));
  ASSERT_TRUE(activate(bb, "Op", "operator", true));
  std::string f = launch_file("activate = [\"L\"]\n[[component]]\nname = \"L\"\n"
                              "binary = \"fb-stub-component\"\n");
  auto r = run_capture({bin("fb-launch"), f, "--name", fbd.name(), "--duration", "0.5"});
  EXPECT_EQ(r.rc, 3) << r.err;
  EXPECT_NE(r.err.find("already served by a live fbd (pid " + std::to_string(fbd.pid()) + ")"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(component(bb, "L").ok()) << "nothing started there";
  r = run_capture({bin("fb-launch"), f, "--name", fbd.name(), "--duration", "0.5", "--attach"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(component_is(bb, "Op", ComponentState::active)) << "the operator's stays active";
  auto info = component(bb, "Op").value();
  ASSERT_EQ(info.holders.size(), 1u);
  EXPECT_EQ(info.holders[0].name, "operator");
  EXPECT_TRUE(bb.alive()) << "and fbd runs on";
  unlink(f.c_str());
}

TEST(Faults, KillingLaunchLeavesNoProcessBehind) {
  std::string name = unique_name("bb");
  RemoveSegment rm{name};
  std::string f = launch_file("activate = [\"A\"]\n[blackboard]\nname = \"" + name +
                              "\"\n"
                              "[[component]]\nname = \"A\"\nbinary = \"fb-stub-component\"\n"
                              "[[component]]\nname = \"B\"\nbinary = \"fb-stub-component\"\n");
  Proc launch({bin("fb-launch"), f});
  std::vector<pid_t> pids;
  ASSERT_TRUE(eventually([&] {
    auto bb = Blackboard::attach(name, "probe");
    if (!bb || !component_is(*bb, "A", ComponentState::active))
      return false;
    pids = {bb->daemon_info().pid, component(*bb, "A")->pid, component(*bb, "B")->pid};
    return true;
  }));
  kill(launch.pid, SIGKILL);
  for (pid_t p : pids)
    EXPECT_TRUE(eventually(
        [&] {
          return !alive(p) || slurp_file("/proc/" + std::to_string(p) + "/stat").find(") Z") !=
                                  std::string::npos;
        },
        5s))
        << "pid " << p << " still runs";
  unlink(f.c_str());
}

// [daily-use] 5: the terminal's Ctrl-C (SIGINT to the whole foreground process group) through
// `fb-launch FILE 2>&1 | head -1`: only fb-launch takes it (every child leads a group of its own,
// fbd too), so the shutdown runs in its order, fb-launch ending it with 0; the pipe's reader gone
// after one line kills nobody by SIGPIPE; no segment is left in /dev/shm. (Before, fbd died of
// SIGPIPE at its next log line and left its 18 MiB segment.)
TEST(Faults, CtrlCThroughAPipeToHeadShutsDownInOrderAndLeavesNoSegment) {
  std::string name = unique_name("bb");
  RemoveSegment rm{name};
  std::string f = launch_file("activate = [\"A\"]\n[blackboard]\nname = \"" + name +
                              "\"\n"
                              "[[component]]\nname = \"A\"\nbinary = \"fb-stub-component\"\n"
                              "[[component]]\nname = \"B\"\nbinary = \"fb-stub-component\"\n");
  const std::string rc_file = "/tmp/" + unique_name("rc") + ".txt";
  pid_t sh = fork();
  if (sh == 0) { // a shell leading its own group, as a terminal's foreground job
    setpgid(0, 0);
    execl("/bin/bash", "bash", "-c",
          (bin("fb-launch") + " " + f + " 2>&1 | head -1 > /dev/null; echo ${PIPESTATUS[0]} > " +
           rc_file)
              .c_str(),
          nullptr);
    _exit(127);
  }
  setpgid(sh, sh);
  pid_t fbd_pid = -1;
  ASSERT_TRUE(eventually([&] {
    auto bb = Blackboard::attach(name, "probe");
    if (!bb || !component_is(*bb, "A", ComponentState::active) ||
        !component_is(*bb, "B", ComponentState::inactive))
      return false;
    fbd_pid = bb->daemon_info().pid;
    return true;
  }));
  ASSERT_TRUE(alive(fbd_pid)) << "fbd outlived the pipe's reader (no SIGPIPE)";
  kill(-sh, SIGINT); // Ctrl-C
  int st = wait_exit(sh, 20s);
  ASSERT_NE(st, -1) << "the job did not end";
  EXPECT_EQ(slurp_file(rc_file), "0\n") << "fb-launch's own shutdown, ended with 0";
  EXPECT_TRUE(eventually([&] { return !alive(fbd_pid); }, 5s));
  EXPECT_FALSE(std::filesystem::exists("/dev/shm/fb." + name)) << "no segment left";
  unlink(f.c_str());
  unlink(rc_file.c_str());
}

// [daily-use] 5: every signal fbd can catch that ends it by default removes its segment: SIGHUP
// (its terminal closed) and SIGQUIT as SIGINT and SIGTERM do (those: "When something fails").
TEST(Faults, HangupOrQuitToFbdRemovesItsSegment) {
  for (int sig : {SIGHUP, SIGQUIT}) {
    Fbd fbd;
    ASSERT_TRUE(fbd.ready());
    const std::string seg = "/dev/shm/fb." + fbd.name();
    ASSERT_TRUE(std::filesystem::exists(seg));
    int st = fbd.stop(sig);
    EXPECT_EQ(exit_code(st), 0) << strsignal(sig);
    EXPECT_FALSE(std::filesystem::exists(seg)) << strsignal(sig);
  }
}

// Every live process's comm, parent and process group, from /proc.
struct ProcRow {
  pid_t pid, ppid, pgrp;
  std::string comm;
};
std::vector<ProcRow> processes() {
  std::vector<ProcRow> out;
  for (auto &e : std::filesystem::directory_iterator("/proc")) {
    std::string n = e.path().filename();
    if (n.find_first_not_of("0123456789") != std::string::npos)
      continue;
    std::string st = slurp_file("/proc/" + n + "/stat");
    auto open = st.find('('), close = st.rfind(')');
    char state = 0;
    int ppid = 0, pgrp = 0;
    if (open != std::string::npos && close != std::string::npos &&
        std::sscanf(st.c_str() + close + 2, "%c %d %d", &state, &ppid, &pgrp) == 3 && state != 'Z')
      out.push_back({std::stoi(n), ppid, pgrp, st.substr(open + 1, close - open - 1)});
  }
  return out;
}
std::size_t group_size(pid_t pgid) {
  std::size_t n = 0;
  for (auto &p : processes())
    n += p.pgrp == pgid;
  return n;
}

// A [[process]] that forks (a wrapper script with two children of its own) is stopped whole:
// by a clean SIGTERM of fb-launch and by its kill -9 (the guard process ends the group).
TEST(Faults, LaunchStopsWhatItsProcessesForked) {
  for (int sig : {SIGTERM, SIGKILL}) {
    std::string script = "/tmp/" + unique_name("wrap") + ".sh";
    {
      std::ofstream w(script);
      w << "#!/bin/sh\nsleep 600 &\nsleep 600 &\nwait\n";
    }
    chmod(script.c_str(), 0755);
    std::string f = launch_file("[[process]]\nname = \"wrapper\"\nbinary = \"" + script + "\"\n");
    Proc launch({bin("fb-launch"), f, "--name", unique_name("bb")});
    pid_t wrapper = -1;
    ASSERT_TRUE(eventually([&] {
      for (auto &p : processes())
        if (p.ppid == launch.pid && p.comm != "fbd")
          wrapper = p.pid;
      return wrapper > 0 && group_size(wrapper) == 3; // sh and its sleeps, a group of their own
    })) << "wrapper "
        << wrapper;
    kill(launch.pid, sig);
    EXPECT_TRUE(eventually([&] { return group_size(wrapper) == 0; }, 10s))
        << (sig == SIGKILL ? "kill -9" : "SIGTERM") << ": " << group_size(wrapper)
        << " of the wrapper's group still run";
    unlink(f.c_str());
    unlink(script.c_str());
  }
}

// [daily-use] 4: a process that cannot start (a wrong scenario path) ends the launch in order,
// saying which and why, instead of leaving the system running on a frozen clock; optional = true
// lets it go on; a required one's end ends the launch with its status.
TEST(Faults, AFailureAtStartOrARequiredEndEndsTheLaunch) {
  std::string f =
      launch_file("[blackboard]\nclock = \"external\"\n[[process]]\nname = \"sim\"\n"
                  "binary = \"fb-sim\"\nargs = [\"--scenario\", \"/nonexistent.toml\"]\n");
  auto r = run_capture({bin("fb-launch"), f, "--name", unique_name("bb"), "--duration", "20"});
  EXPECT_EQ(r.rc, 1) << r.err;
  EXPECT_NE(r.err.find("/nonexistent.toml"), std::string::npos) << "fb-sim's own line: " << r.err;
  EXPECT_NE(r.err.find("'sim' failed at start (exit 1"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("segment removed"), std::string::npos) << "fbd stopped in order: " << r.err;
  std::string opt = launch_file("[[process]]\nname = \"probe\"\nbinary = \"/bin/false\"\n"
                                "optional = true\n");
  r = run_capture({bin("fb-launch"), opt, "--name", unique_name("bb"), "--duration", "1"});
  EXPECT_EQ(r.rc, 0) << "optional: the launch goes on\n" << r.err;
  const std::string job = "/tmp/" + unique_name("job") + ".sh"; // it takes fb-launch's arguments
  std::ofstream(job) << "#!/bin/sh\nsleep 2.5\n";
  chmod(job.c_str(), 0755);
  std::string req =
      launch_file("[[process]]\nname = \"job\"\nbinary = \"" + job + "\"\nrequired = true\n");
  r = run_capture({bin("fb-launch"), req, "--name", unique_name("bb"), "--duration", "60"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("'job' is required (its entry says so): stopping"), std::string::npos)
      << r.err;
  unlink(f.c_str()), unlink(opt.c_str()), unlink(req.c_str()), unlink(job.c_str());
}

TEST(Faults, RestartsBackOffAndGiveUp) {
  std::string f = launch_file("[[process]]\nname = \"quitter\"\nbinary = \"/bin/false\"\n"
                              "restart = \"always\"\nmax_restarts = 3\nrestart_window = 60\n");
  auto r = run_capture({bin("fb-launch"), f, "--name", unique_name("bb"), "--duration", "2.5"});
  EXPECT_EQ(r.rc, 0) << "not a root: the system runs on\n" << r.err;
  std::size_t n = 0;
  for (std::size_t p = 0; (p = r.err.find("restarting 'quitter'", p)) != std::string::npos; ++p)
    ++n;
  EXPECT_EQ(n, 3u) << r.err;
  EXPECT_NE(r.err.find("restarting 'quitter' in 0.4 s"), std::string::npos)
      << "doubling: " << r.err;
  EXPECT_NE(r.err.find("giving up on 'quitter': 3 restarts within 60 s"), std::string::npos)
      << r.err;
  unlink(f.c_str());
}
