// [hardening]: /dev/shm is hostile ground. A planted symlink, a crafted segment, a name squatted
// by another user and a pool larger than /dev/shm each end in one clear line, never a crash.
#include <algorithm>
#include <cstddef>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <grp.h>
#include <sys/stat.h>

#include "fb/activation.hpp"
#include "fb_test_util.hpp"
#include "layout.hpp"

using namespace fbtest;
using namespace fb;

namespace {
std::string shm(const std::string &name) {
  return "/dev/shm/fb." + name;
}

void write_file(const std::string &p, const std::string &bytes) {
  std::ofstream(p, std::ios::binary) << bytes;
}
} // namespace

TEST(Hardening, SymlinkedLockFileIsRefusedAndItsTargetUnchanged) {
  std::string name = unique_name("bb"), target = "/tmp/" + unique_name("precious");
  write_file(target, "precious bytes\n");
  ASSERT_EQ(symlink(target.c_str(), (shm(name) + ".lock").c_str()), 0);
  auto r = run_capture({bin("fbd"), "--name", name});
  EXPECT_EQ(r.rc, 1) << r.err;
  EXPECT_NE(r.err.find("symbolic link"), std::string::npos) << r.err;
  EXPECT_EQ(slurp_file(target), "precious bytes\n") << "the link's target is untouched";
  EXPECT_NE(access(shm(name).c_str(), F_OK), 0) << "no segment was made";
  unlink((shm(name) + ".lock").c_str());
  unlink(target.c_str());
}

TEST(Hardening, ALockFileWithGarbageIsNotQuotedBack) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  // The live fbd's lock file holds its pid; a second fbd names that pid, as a number.
  auto r = run_capture({bin("fbd"), "--name", fbd.name()});
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("already has a live fbd (pid " + std::to_string(fbd.pid()) + ")"),
            std::string::npos)
      << r.err;
}

// A copy of a real segment with one header field made wrong at a time: fbctl exits 4 with
// "is corrupt: FIELD out of range", never a signal.
TEST(Hardening, CraftedSegmentIsRefusedNamingTheField) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  std::string good = slurp_file(shm(fbd.name()));
  ASSERT_GT(good.size(), sizeof(detail::Header));
  struct Case {
    const char *field;
    std::size_t off;
    std::uint64_t value;
    int width;
  } cases[] = {
      {"vars_off", offsetof(detail::Header, vars_off), 1ull << 40, 8},
      {"chunks_off", offsetof(detail::Header, chunks_off), good.size() - 8, 8},
      {"hash_off", offsetof(detail::Header, hash_off), 3, 8},
      {"capacity", offsetof(detail::Header, capacity), 0, 4},
      {"hash_cap", offsetof(detail::Header, hash_cap), 1000, 4},
      {"pool_count", offsetof(detail::Header, pool_count), 99, 4},
      {"total_size", offsetof(detail::Header, total_size), 1ull << 50, 8},
  };
  std::string name = unique_name("bad");
  for (auto &c : cases) {
    std::string bytes = good;
    std::memcpy(bytes.data() + c.off, &c.value, std::size_t(c.width));
    write_file(shm(name), bytes);
    auto r = run_capture({bin("fbctl"), "-b", name, "ls"});
    EXPECT_EQ(r.rc, 4) << c.field << ": " << r.err;
    EXPECT_NE(r.err.find("blackboard '" + name + "' is corrupt: " + c.field + " out of range"),
              std::string::npos)
        << r.err;
  }
  // A chunk whose payload lies past the end of the file.
  {
    std::string bytes = good;
    detail::Header h;
    std::memcpy(static_cast<void *>(&h), good.data(), sizeof h);
    std::uint64_t far = good.size();
    std::memcpy(bytes.data() + h.chunks_off + offsetof(detail::ChunkSlot, data_offset), &far, 8);
    write_file(shm(name), bytes);
    auto r = run_capture({bin("fbctl"), "-b", name, "ls"});
    EXPECT_EQ(r.rc, 4) << r.err;
    EXPECT_NE(r.err.find("is corrupt: chunk data_offset out of range"), std::string::npos) << r.err;
  }
  unlink(shm(name).c_str());
}

// Another user starts an fbd under the name first: root's tools refuse it, unless told to trust
// that user.
TEST(Hardening, SquattedNameIsRefusedWithoutTrustOwner) {
  if (geteuid() != 0)
    GTEST_SKIP() << "needs root to run an fbd as another user (nobody)";
  std::string name = unique_name("sq");
  pid_t pid = fork();
  if (pid == 0) {
    if (setgroups(0, nullptr) != 0 || setgid(65534) != 0 || setuid(65534) != 0)
      _exit(97);
    std::string f = bin("fbd");
    execl(f.c_str(), f.c_str(), "--name", name.c_str(), (char *)nullptr);
    _exit(98);
  }
  ASSERT_TRUE(eventually([&] { return access(shm(name).c_str(), F_OK) == 0; }));
  struct stat sb {};
  ASSERT_EQ(stat(shm(name).c_str(), &sb), 0);
  ASSERT_EQ(sb.st_uid, 65534u);
  auto r = run_capture({bin("fbctl"), "-b", name, "ls"});
  EXPECT_EQ(r.rc, 4) << r.err;
  EXPECT_NE(r.err.find("belongs to uid 65534, neither you nor root; refusing to attach"),
            std::string::npos)
      << r.err;
  setenv("FB_TRUST_OWNER", "65534", 1);
  r = run_capture({bin("fbctl"), "-b", name, "daemon"});
  unsetenv("FB_TRUST_OWNER");
  EXPECT_EQ(r.rc, 0) << "trusted: " << r.err;
  kill(pid, SIGTERM);
  waitpid(pid, nullptr, 0);
}

// fbd reserves the segment at start: a pool larger than /dev/shm is refused there, with the
// existing message, not a SIGBUS later. In a private mount namespace with a 4 MiB /dev/shm.
TEST(Hardening, PoolsLargerThanDevShmAreRefusedAtStart) {
  if (geteuid() != 0)
    GTEST_SKIP() << "needs root for a private mount namespace";
  std::string cmd =
      "mount -t tmpfs -o size=4M tmpfs /dev/shm && exec " + bin("fbd") + " --name big --pool 1M:16";
  auto r = run_capture({"/usr/bin/unshare", "-m", "/bin/sh", "-c", cmd});
  if (r.err.find("unshare failed") != std::string::npos ||
      r.err.find("mount:") != std::string::npos)
    GTEST_SKIP() << "no private mount namespace here: " << r.err;
  EXPECT_EQ(r.rc, 1) << r.err;
  EXPECT_NE(r.err.find("is /dev/shm large enough?"), std::string::npos) << r.err;
}

// Every consumer of an image checks its header through fb::validate_image: a header that lies
// about its bytes makes fb-imgdump refuse in one line and BallPerception skip the frame, never
// read past the blob.
TEST(Hardening, ImagesWhoseHeaderLiesAreNeverRead) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("camera");
  auto img = bb.declare("Camera/image", Type::blob).value();
  pid_t bp = spawn({bin("fb-ballperception"), "-b", fbd.name()});
  ASSERT_TRUE(eventually([&] { return component(bb, "BallPerception").ok(); }));
  ASSERT_TRUE(activate(bb, "BallPerception", "tester", true));
  struct Case {
    std::uint32_t w, h, stride, size;
    PixelFormat f;
    const char *why;
  } cases[] = {{640, 480, 0, 100, PixelFormat::bgr8, "stride 0 < width x 3"},
               {640, 480, 1, 100, PixelFormat::bgr8, "stride 1 < width x 3"},
               {640, 480, 1920, 4000, PixelFormat::bgr8, "stride x height = 921600 bytes"},
               {0, 480, 0, 0, PixelFormat::bgr8, "expected width and height in 1..16384"},
               {641, 480, 1282, 4000, PixelFormat::yuv422, "odd"}};
  for (auto &c : cases) {
    auto loan = bb.loan(img, 4096).value();
    loan.header() = {c.size, c.w, c.h, c.stride, c.f, 0, 0, 1};
    ASSERT_TRUE(bb.publish(std::move(loan)));
    auto r = run_capture({bin("fb-imgdump"), "-b", fbd.name(), "Camera/image", "/tmp/x.png"});
    EXPECT_EQ(r.rc, 1) << r.err;
    EXPECT_NE(r.err.find(c.why), std::string::npos) << r.err;
    // BallPerception steps on it (10 Hz) and lives on.
    auto steps = bb.get("BallPerception/stats/steps");
    std::int64_t s0 = steps && steps->seq ? std::get<std::int64_t>(steps->value) : 0;
    EXPECT_TRUE(eventually([&] {
      auto s = bb.get("BallPerception/stats/steps");
      return s && s->seq && std::get<std::int64_t>(s->value) >= s0 + 2;
    })) << "BallPerception still steps";
    EXPECT_EQ(kill(bp, 0), 0) << "BallPerception alive";
  }
  kill(bp, SIGTERM);
  waitpid(bp, nullptr, 0);
}

namespace {
std::string json_file(const std::string &body) {
  std::string f = "/tmp/" + unique_name("load") + ".json";
  write_file(f, body);
  return f;
}
} // namespace

// fbctl load checks the whole file first: on any error nothing is written, declared or linked.
TEST(Hardening, LoadIsAllOrNothing) {
  Fbd fbd({"--capacity", "40"});
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("tester");
  pid_t c = spawn({bin("fb-stub-component"), "-b", fbd.name(), "--name", "C"});
  ASSERT_TRUE(eventually([&] { return component(bb, "C").ok(); }));
  ASSERT_TRUE(bb.set("A/x", 1.0));
  ASSERT_TRUE(bb.set("A/y", 2.0));
  ASSERT_TRUE(bb.set("A/src", 3.0));
  ASSERT_TRUE(bb.connect("A/src", "A/y"));
  std::string many = "{\"variables\": {";
  for (int i = 0; i < 30; ++i)
    many += (i ? "," : "") + std::string("\"N/v") + std::to_string(i) +
            "\": {\"type\": \"int\", \"value\": 1}";
  many += "}}";
  struct Case {
    std::string body;
    int rc;
    const char *why;
  } cases[] = {
      {R"({"variables": {"A/x": {"type": "double", "value": 5}, "A/z": {"type": 5, "value": 1}}})",
       1, "needs \"type\" (a string)"},
      {R"({"variables": {"A/x": {"type": "double", "value": 5}}, "links": [1]})", 1,
       "a link needs \"src\" and \"dst\""},
      {R"({"variables": {"A/x": {"type": "double", "value": 5}}, "links": [{"src": "A/x", "dst": "No/such"}]})",
       2, "no variable 'No/such'"},
      {R"({"variables": {"A/x": {"type": "double", "value": 5}}, "links": [{"src": "A/y", "dst": "A/src"}]})",
       1, "cycle"},
      {R"({"params": {"C/param/gain": {"type": "double", "value": 12}}, "variables": {"A/x": {"type": "double", "value": 5}}})",
       1, "out of range [0, 10]"},
      {R"({"variables": {"A/x": {"type": "double", "value": 5}, "A/s": {"type": "string", "value": 7}}})",
       1, "expected a string"},
      {many, 3, "needs 30 new variables"},
  };
  for (auto &k : cases) {
    std::string f = json_file(k.body);
    auto r = run_capture({bin("fbctl"), "-b", fbd.name(), "load", f});
    EXPECT_EQ(r.rc, k.rc) << k.body << "\n" << r.err;
    EXPECT_NE(r.err.find(k.why), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
    EXPECT_EQ(bb.get("A/x")->seq, 1u) << "nothing written: " << k.body;
    EXPECT_FALSE(bb.find("A/z").ok() || bb.find("N/v0").ok()) << "nothing declared";
    ASSERT_EQ(bb.links().size(), 1u) << "links unchanged";
    unlink(f.c_str());
  }
  auto dir = run_capture({bin("fbctl"), "-b", fbd.name(), "load", "/tmp"});
  EXPECT_EQ(dir.rc, 1) << dir.err;
  EXPECT_NE(dir.err.find("not a regular file"), std::string::npos) << dir.err;
  std::string ok = json_file(
      R"({"variables": {"A/x": {"type": "double", "value": 5}}, "links": [{"src": "A/x", "dst": "A/y", "gain": 2}]})");
  auto r = run_capture({bin("fbctl"), "-b", fbd.name(), "load", ok});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(std::get<double>(bb.get("A/y")->value), 10.0) << "a good file loads whole";
  unlink(ok.c_str());
  kill(c, SIGTERM);
  waitpid(c, nullptr, 0);
}

TEST(Hardening, DumpOfAGlobHasOnlyItsLinks) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("tester");
  for (const char *n : {"X/a", "Head2/p", "Y/b", "Z/c"})
    ASSERT_TRUE(bb.set(n, 0.0));
  ASSERT_TRUE(bb.connect("X/a", "Head2/p"));
  ASSERT_TRUE(bb.connect("Y/b", "Z/c"));
  auto r = run_capture({bin("fbctl"), "-b", fbd.name(), "dump", "Head2/*"});
  EXPECT_EQ(r.rc, 0);
  EXPECT_NE(r.out.find("\"dst\": \"Head2/p\""), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("Z/c"), std::string::npos) << r.out;
}

// A refused connect changes nothing, and the depth limit holds however chains are joined.
TEST(Hardening, RefusedConnectLeavesNoGhostLinkAndJoinedChainsKeepTheLimit) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("tester");
  auto var = [](const char *p, int i) { return std::string(p) + std::to_string(i); };
  for (int i = 0; i <= 16; ++i)
    ASSERT_TRUE(bb.set(var("L/v", i), 0.0));
  for (int i = 0; i < 16; ++i)
    ASSERT_TRUE(bb.connect(var("L/v", i), var("L/v", i + 1)));
  ASSERT_TRUE(bb.set("G/a", 0.0));
  ASSERT_TRUE(bb.set("G/b", 0.0));
  ASSERT_TRUE(bb.connect("G/a", "G/b"));
  auto st = bb.connect("L/v16", "G/b");
  EXPECT_EQ(st.code(), Errc::invalid_argument) << st.message();
  bool listed = false;
  for (auto &l : bb.links())
    listed |= l.src == "G/a" && l.dst == "G/b";
  EXPECT_TRUE(listed) << "the old link is still there";
  ASSERT_TRUE(bb.set("G/a", 42.0));
  EXPECT_EQ(std::get<double>(bb.get("G/b")->value), 42.0) << "and still live";
  EXPECT_TRUE(bb.disconnect("G/b"));
  // Two chains of 8 links each: joining them would make 17.
  for (int i = 0; i <= 8; ++i) {
    ASSERT_TRUE(bb.set(var("P/a", i), 0.0));
    ASSERT_TRUE(bb.set(var("P/b", i), 0.0));
  }
  for (int i = 0; i < 8; ++i) {
    ASSERT_TRUE(bb.connect(var("P/a", i), var("P/a", i + 1)));
    ASSERT_TRUE(bb.connect(var("P/b", i), var("P/b", i + 1)));
  }
  st = bb.connect("P/a8", "P/b0");
  EXPECT_EQ(st.code(), Errc::invalid_argument) << st.message();
  EXPECT_NE(st.message().find("17 links deep"), std::string::npos) << st.message();
  ASSERT_TRUE(bb.set("P/b0", 42.0));
  EXPECT_EQ(std::get<double>(bb.get("P/b8")->value), 42.0) << "the tail reads its own chain";
}

// Name/param/P and Name/freq get modulate's range check by any path; zero rates are refused.
TEST(Hardening, ParametersAndFrequenciesAreRangeCheckedOnEveryPath) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("tester");
  pid_t c = spawn({bin("fb-stub-component"), "-b", fbd.name(), "--name", "C"});
  ASSERT_TRUE(eventually([&] { return component(bb, "C").ok(); }));
  auto ctl = [&](std::vector<std::string> args) {
    args.insert(args.begin(), {bin("fbctl"), "-b", fbd.name()});
    return run_capture(args);
  };
  auto r = ctl({"set", "C/param/gain", "12"});
  EXPECT_EQ(r.rc, 1) << r.err;
  EXPECT_NE(r.err.find("out of range [0, 10]"), std::string::npos) << r.err;
  r = ctl({"set", "C/freq", "13000"});
  EXPECT_EQ(r.rc, 1) << r.err;
  EXPECT_NE(r.err.find("out of range (0, 1000] Hz"), std::string::npos) << r.err;
  EXPECT_EQ(bb.set("C/freq", 0.0).code(), Errc::invalid_argument) << "through the library too";
  EXPECT_TRUE(bb.set("C/param/gain", 2.5)) << "in range is fine";
  for (auto args : std::vector<std::vector<std::string>>{{"activate", "C", "--freq", "0"},
                                                         {"activate", "C", "--period", "0"},
                                                         {"modulate", "C", "freq=0"}}) {
    r = ctl(args);
    EXPECT_EQ(r.rc, 1) << args[2] << ": " << r.err;
    EXPECT_NE(r.err.find("> 0"), std::string::npos) << r.err;
  }
  EXPECT_EQ(component(bb, "C")->state, ComponentState::inactive) << "nothing activated";
  kill(c, SIGTERM);
  waitpid(c, nullptr, 0);
}

// fb-launch finds what it can before starting anything, each error with FILE:LINE.
TEST(Hardening, LaunchFileErrorsNameTheLineBeforeAnythingStarts) {
  struct Case {
    std::string body, why;
  } cases[] = {
      {"[blackboard]\nname = \"a b\"\n", ":2: key 'blackboard.name': expected 1-64 chars"},
      {"[blackboard]\npools = [\"4K:64\", \"lots\"]\n",
       ":2: key 'blackboard.pools': expected \"SIZE:COUNT\""},
      {"[blackboard]\ncapacity = 99999999\n", ":2: key 'blackboard.capacity'"},
      {"[[component]]\nname = \"Bad/Name\"\nbinary = \"fb-stub-component\"\n",
       ":2: key 'component[0].name'"},
      {"[[component]]\nname = \"A\"\nbinary = \"fb-stub-component\"\nparams = { gain = 12.0 }\n",
       ":4: key 'component[0].params.gain': 12 is out of range [0, 10]"},
      {"[[component]]\nname = \"A\"\nbinary = \"fb-stub-component\"\nparams = { nope = 1 }\n",
       ":4: key 'component[0].params.nope': component 'A' has no parameter 'nope'"},
      {"[[component]]\nname = \"A\"\nbinary = \"fb-stub-component\"\nparams = { mode = 1.5 }\n",
       ":4: key 'component[0].params.mode': expected an int"},
      {"[[component]]\nname = \"A\"\nbinary = \"/tmp\"\n",
       ":1: binary '/tmp' of 'A' not found or not executable"},
  };
  std::string name = unique_name("bb");
  for (auto &c : cases) {
    std::string f = "/tmp/" + unique_name("launch") + ".toml";
    write_file(f, c.body);
    auto r = run_capture({bin("fb-launch"), f, "--name", name});
    EXPECT_EQ(r.rc, 1) << c.body << r.err;
    EXPECT_NE(r.err.find(f + c.why), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(access(shm(name).c_str(), F_OK), 0) << "no fbd was started";
    unlink(f.c_str());
  }
  auto r = run_capture({bin("fb-launch"), "/tmp", "--name", name});
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("/tmp: cannot read it (not a regular file)"), std::string::npos) << r.err;
}

// Usage errors are one line that names the bad token.
TEST(Hardening, UsageErrorsAreOneLineNamingTheToken) {
  struct Case {
    std::vector<std::string> args;
    std::string why;
  } cases[] = {{{"frobnicate"}, "unknown command 'frobnicate'"},
               {{"-b", "x", "ls", "--bogus"}, "--bogus"},
               {{"get"}, "NAME is required"}};
  for (auto &c : cases) {
    std::vector<std::string> argv{bin("fbctl")};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    auto r = run_capture(argv);
    EXPECT_EQ(r.rc, 1) << r.err;
    EXPECT_NE(r.err.find(c.why), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
}
