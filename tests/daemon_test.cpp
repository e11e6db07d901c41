// fbd as a process: one per name, stale segments, restart, bad arguments, version and permission
// errors, health under sys/, hung-process detection.
#include "fb_test_util.hpp"

#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <sys/stat.h>

#include "layout.hpp"
#include "shared.hpp"

using namespace fb;
using namespace fbtest;

namespace {

// Runs a command, returns {exit code, stderr}.
std::pair<int, std::string> run(const std::vector<std::string> &argv) {
  auto r = run_capture(argv);
  return {r.rc, r.err};
}

bool exists(const std::string &p) {
  return access(p.c_str(), F_OK) == 0;
}

} // namespace

TEST(Daemon, AttachWithNoFbdSaysSo) {
  auto r = Blackboard::attach(unique_name("none"), "x");
  EXPECT_EQ(r.code(), Errc::no_daemon);
  EXPECT_NE(r.message().find("is fbd running?"), std::string::npos) << r.message();
}

TEST(Daemon, ASecondFbdOnTheSameNameIsRefused) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto [st, err] = run({bin("fbd"), "--name", fbd.name()});
  EXPECT_EQ(st, 1);
  EXPECT_NE(err.find("already has a live fbd"), std::string::npos) << err;
  EXPECT_TRUE(fbd.attach().declare("Still/works", Type::int64)) << "the first one is untouched";
}

TEST(Daemon, RemovesItsSegmentOnSigtermAndSigint) {
  for (int sig : {SIGTERM, SIGINT}) {
    Fbd fbd;
    ASSERT_TRUE(fbd.ready());
    std::string path = detail::segment_path(fbd.name());
    EXPECT_TRUE(exists(path));
    EXPECT_EQ(exit_code(fbd.stop(sig)), 0);
    EXPECT_FALSE(exists(path));
    EXPECT_EQ(Blackboard::attach(fbd.name()).code(), Errc::no_daemon);
  }
}

TEST(Daemon, AStaleSegmentIsDetectedAndReplaced) {
  std::string name = unique_name("stale");
  {
    Fbd fbd({}, name);
    ASSERT_TRUE(fbd.ready());
    ASSERT_TRUE(fbd.attach().set("Old/x", 1.0));
    fbd.stop(SIGKILL);
  }
  EXPECT_TRUE(exists(detail::segment_path(name))) << "a killed fbd leaves its segment";
  auto r = Blackboard::attach(name);
  EXPECT_EQ(r.code(), Errc::no_daemon);
  EXPECT_NE(r.message().find("stale"), std::string::npos) << r.message();
  Fbd again({}, name);
  ASSERT_TRUE(again.ready());
  auto bb = again.attach();
  EXPECT_EQ(bb.find("Old/x").code(), Errc::not_found) << "a fresh blackboard";
  EXPECT_TRUE(bb.set("New/x", 2.0));
}

TEST(Daemon, ClientsSurviveARestartByReattaching) {
  std::string name = unique_name("restart");
  auto fbd = std::make_unique<Fbd>(std::vector<std::string>{}, name);
  ASSERT_TRUE(fbd->ready());
  auto bb = fbd->attach();
  ASSERT_TRUE(bb.set("R/x", 1.0));
  fbd.reset();
  EXPECT_EQ(bb.wait_for_change("R/x", 1, after(1s)).code(), Errc::no_daemon);
  fbd = std::make_unique<Fbd>(std::vector<std::string>{}, name);
  ASSERT_TRUE(fbd->ready());
  auto bb2 = fbd->attach();
  EXPECT_TRUE(bb2.set("R/x", 2.0));
}

TEST(Daemon, BadArgumentsAreNamedAndNothingIsCreated) {
  std::string name = unique_name("bad");
  struct Case {
    std::vector<std::string> args;
    std::string expect;
  } cases[] = {
      {{"--pool", "abc"}, "bad --pool 'abc'"},   {{"--pool", "0:4"}, "bad --pool '0:4'"},
      {{"--pool", "4K:0"}, "bad --pool '4K:0'"}, {{"--pool", "4K:x"}, "bad --pool '4K:x'"},
      {{"--mode", "999"}, "bad --mode '999'"},   {{"--capacity", "0"}, "capacity"},
      {{"--capacity", "lots"}, "capacity"},      {{"--clock", "sundial"}, "clock"},
  };
  for (auto &c : cases) {
    std::vector<std::string> argv{bin("fbd"), "--name", name};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    auto [st, err] = run(argv);
    EXPECT_NE(st, 0) << c.args[0];
    EXPECT_NE(err.find(c.expect), std::string::npos) << err;
    EXPECT_FALSE(exists(detail::segment_path(name)));
  }
  auto [st, err] = run({bin("fbd"), "--name", "has space"});
  EXPECT_EQ(st, 1);
  EXPECT_NE(err.find("bad blackboard name 'has space'"), std::string::npos) << err;
}

TEST(Daemon, ForeignOrOtherVersionSegmentsAreRefusedClearly) {
  std::string name = unique_name("foreign");
  std::string path = detail::segment_path(name);
  {
    std::ofstream f(path);
    f << std::string(8192, 'z');
  }
  auto r = Blackboard::attach(name);
  EXPECT_EQ(r.code(), Errc::version_mismatch);
  EXPECT_NE(r.message().find("not a followball blackboard"), std::string::npos) << r.message();
  {
    std::string buf(8192, '\0');
    auto *h = reinterpret_cast<detail::Header *>(buf.data());
    std::uint64_t magic = detail::kMagic;
    std::memcpy(reinterpret_cast<char *>(&h->magic), &magic, 8);
    h->layout_version = 999;
    h->header_size = sizeof(detail::Header);
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(buf.data(), std::streamsize(buf.size()));
  }
  r = Blackboard::attach(name);
  EXPECT_EQ(r.code(), Errc::version_mismatch);
  EXPECT_NE(r.message().find("layout version 999"), std::string::npos) << r.message();
  unlink(path.c_str());
}

TEST(Daemon, PermissionDeniedIsAClearErrorNotACrash) {
  Fbd fbd({"--mode", "0600"});
  ASSERT_TRUE(fbd.ready());
  struct stat sb {};
  ASSERT_EQ(stat(detail::segment_path(fbd.name()).c_str(), &sb), 0);
  EXPECT_EQ(sb.st_mode & 0777, 0600u);
  if (geteuid() != 0)
    GTEST_SKIP() << "needs root to become another user";
  pid_t child = fork_child([&] {
    if (setgid(65534) != 0 || setuid(65534) != 0)
      return 2;
    auto r = Blackboard::attach(fbd.name(), "intruder");
    if (r.code() != Errc::permission)
      return 3;
    if (r.message().find("permission denied") == std::string::npos)
      return 4;
    return 0;
  });
  EXPECT_EQ(exit_code(wait_exit(child)), 0);
}

TEST(Daemon, PublishesItsHealthUnderSys) {
  Fbd fbd({"--capacity", "100", "--pool", "2K:5"});
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("watcher");
  ASSERT_TRUE(eventually([&] { return bb.get("sys/procs/attached").ok(); }));
  auto up1 = bb.read_as<double>(bb.find("sys/uptime_s").value())->value;
  ASSERT_TRUE(bb.wait_for_change("sys/uptime_s", bb.get("sys/uptime_s")->seq, after(5s)));
  EXPECT_GT(bb.read_as<double>(bb.find("sys/uptime_s").value())->value, up1);
  EXPECT_EQ(std::get<std::int64_t>(bb.get("sys/vars/capacity")->value), 100);
  EXPECT_EQ(std::get<std::int64_t>(bb.get("sys/pool/0/chunk_size")->value), 2048);
  EXPECT_EQ(std::get<std::int64_t>(bb.get("sys/pool/0/count")->value), 5);
  EXPECT_EQ(std::get<std::string>(bb.get("sys/clock")->value), "wall");
  EXPECT_TRUE(eventually([&] {
    auto a = bb.get("sys/procs/attached");
    return a && std::get<std::int64_t>(a->value) >= 2; // fbd itself + us (+ the probe, maybe)
  }));
  // sys/ does not eat into --capacity: 100 user variables fit.
  for (int k = 0; k < 100; ++k)
    ASSERT_TRUE(bb.declare("U/v" + std::to_string(k), Type::int64)) << k;
  EXPECT_EQ(bb.declare("U/one_more", Type::int64).code(), Errc::full);
}

TEST(Daemon, AProcessThatMissesItsHeartbeatIsShownHung) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  (void)fbd.attach().declare("H/go", Type::boolean);
  pid_t child = fork_child([&] {
    auto b = fbd.attach("sleepy");
    b.heartbeat(200);
    (void)b.set("H/go", true);
    for (;;) {
      b.heartbeat(200);
      std::this_thread::sleep_for(20ms);
    }
    return 0;
  });
  auto bb = fbd.attach();
  ASSERT_TRUE(bb.wait_for_change("H/go", 0, after(10s)));
  auto state = [&] {
    for (auto &p : bb.processes())
      if (p.name == "sleepy")
        return p.state;
    return std::string("?");
  };
  EXPECT_EQ(state(), "alive");
  kill(child, SIGSTOP);
  EXPECT_TRUE(eventually([&] { return state() == "hung"; }, 5000ms));
  kill(child, SIGCONT);
  EXPECT_TRUE(eventually([&] { return state() == "alive"; }, 5000ms));
  kill(child, SIGKILL);
  wait_exit(child);
  EXPECT_TRUE(eventually([&] { return state() == "dead"; }, 5000ms));
}
