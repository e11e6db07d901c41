// fb-bridge and fbctl --remote with DDS Security (Cyclone's authentication, access-control and
// cryptography plugins), the team made by scripts/dds-security as the README says: a robot and a
// PC (read-write) and a viewer (read-only). Who is not of the team sees and writes nothing; a
// member writes only what its permissions grant.
#include <gtest/gtest.h>

#include <cstring>
#include <fcntl.h>

#include "bridge_util.hpp"
#include "dds_link.hpp"

using namespace fb;
using namespace fbtest;
using namespace std::chrono_literals;

namespace {

// A team (robot, pc, viewer:ro) in a folder of its own, made once for the suite.
class Secure : public ::testing::Test {
protected:
  static void SetUpTestSuite() {
    team_ = new std::string("/tmp/" + unique_name("team"));
    auto r = run_capture(
        {std::string(FB_SOURCE_DIR) + "/scripts/dds-security", *team_, "robot", "pc", "viewer:ro"},
        60s);
    made_ = r.rc == 0;
    if (!made_)
      std::fprintf(stderr, "scripts/dds-security: %s%s\n", r.out.c_str(), r.err.c_str());
  }
  static void TearDownTestSuite() {
    (void)run_capture({"rm", "-rf", *team_});
    delete team_;
  }
  void SetUp() override {
    ASSERT_TRUE(made_) << "scripts/dds-security failed";
    ASSERT_TRUE(robot.ready() && pc.ready());
    ASSERT_TRUE(br.set("Test/x", 42.0));
  }
  static std::string member(const char *name) { return *team_ + "/" + name; }
  Captured fbctl(const std::vector<std::string> &security, std::vector<std::string> args) {
    std::vector<std::string> argv{bin("fbctl"), "--remote", "--loopback", "--domain", domain()};
    argv.insert(argv.end(), security.begin(), security.end());
    argv.insert(argv.end(), args.begin(), args.end());
    return run_capture(argv, 30s);
  }
  static std::string *team_;
  static bool made_;
  Fbd robot, pc;
  Blackboard br = robot.attach("robot"), bp = pc.attach("pc");
};
std::string *Secure::team_ = nullptr;
bool Secure::made_ = false;

} // namespace

// Two authenticated bridges carry a variable both ways; an authenticated fbctl reads through the
// robot's; an fbctl, a raw Cyclone peer and a Fast DDS client without credentials see nothing
// and write nothing.
TEST_F(Secure, MembersTalkAndStrangersSeeAndWriteNothing) {
  BridgeProc pr(robot.name(),
                {"--security", member("robot"), "--mirror", "*", "--allow-write", "Test/*"});
  BridgeProc pp(pc.name(), {"--security", member("pc"), "--mirror", "*", "--allow-write", "*"});
  ASSERT_TRUE(eventually([&] { return num(bp, "Test/x") == 42.0; }, 30s)) << pr.log() << pp.log();
  ASSERT_TRUE(bp.set("Test/y", 7.0));
  EXPECT_TRUE(eventually([&] { return num(br, "Test/y") == 7.0; }, 10s)) << "and back";
  auto got = fbctl({"--security", member("pc")}, {"-b", robot.name(), "get", "Test/x"});
  EXPECT_EQ(got.rc, 0) << got.err;
  EXPECT_EQ(got.out, "42\n");
  // Strangers: no credentials.
  auto stranger = fbctl({}, {"-b", robot.name(), "get", "Test/x"});
  EXPECT_EQ(stranger.rc, 4) << "no bridge answers a stranger: " << stranger.out << stranger.err;
  EXPECT_EQ(stranger.out.find("42"), std::string::npos);
  dds::Options o;
  o.loopback = true;
  o.domain = std::uint32_t(std::stoi(domain()));
  auto raw = dds::open(o);
  ASSERT_TRUE(raw) << raw.message();
  dds_qos_t *qs = dds::qos_state();
  dds_entity_t w = dds_create_writer(raw->participant, raw->state, qs, nullptr);
  dds_delete_qos(qs);
  fb_dds_Variable v;
  std::memset(&v, 0, sizeof v);
  dds::put(v.blackboard, "stranger");
  dds::put(v.name, "Test/x");
  dds::put(v.origin, "stranger:1");
  v.seq = 9;
  (void)dds::to_dds(Value{-1.0}, v.value);
  for (int i = 0; i < 20; ++i)
    ASSERT_EQ(dds_write(w, &v), DDS_RETCODE_OK);
#ifdef FB_HAVE_FASTDDS
  auto fast =
      run_capture({bin("fb-fastdds-client"), "--domain", domain(), "--blackboard", robot.name(),
                   "--read", "Test/x", "--set", "Test/x=-2", "--seconds", "5"},
                  30s);
  EXPECT_EQ(fast.rc, 1) << "a Fast DDS client without credentials: " << fast.out;
  EXPECT_EQ(fast.out.find("read Test/x"), std::string::npos) << fast.out;
#endif
  // Written by a member after the strangers: it lands, theirs never did.
  ASSERT_TRUE(bp.set("Test/y", 8.0));
  EXPECT_TRUE(eventually([&] { return num(br, "Test/y") == 8.0; }, 10s));
  EXPECT_EQ(num(br, "Test/x"), 42.0) << "a stranger's sample landed";
  EXPECT_EQ(br.get("Test/x")->seq, 1u);
  dds_delete(raw->participant);
}

// The viewer (read-only permissions) follows a watch but may not command, and its security
// plugin refuses it a writer of a topic its permissions lack; the PC may.
TEST_F(Secure, AMemberWritesOnlyWhatItsPermissionsGrant) {
  BridgeProc pr(robot.name(),
                {"--security", member("robot"), "--publish", "*", "--allow-write", "Test/*"});
  close(open((member("viewer") + "/watch.txt").c_str(), O_CREAT | O_WRONLY, 0644));
  pid_t watch = spawn({"/bin/sh", "-c",
                       "exec " + bin("fbctl") + " --remote --loopback --domain " + domain() +
                           " --security " + member("viewer") + " -b " + robot.name() +
                           " watch Test/x > " + member("viewer") + "/watch.txt"});
  ASSERT_GT(watch, 0);
  // A watch shows changes: written until the viewer has shown one.
  EXPECT_TRUE(eventually(
      [&] {
        (void)br.set("Test/x", 43.0);
        return slurp_file(member("viewer") + "/watch.txt").find("Test/x = 43") != std::string::npos;
      },
      30s))
      << "the viewer watches";
  kill(watch, SIGTERM);
  waitpid(watch, nullptr, 0);
  auto set = fbctl({"--security", member("viewer")}, {"-b", robot.name(), "set", "Test/x", "1"});
  EXPECT_EQ(set.rc, 3) << set.err;
  EXPECT_NE(set.err.find("do not let it send commands"), std::string::npos) << set.err;
  dds::Options o;
  o.loopback = true;
  o.domain = std::uint32_t(std::stoi(domain()));
  o.security = member("viewer");
  auto link = dds::open(o);
  ASSERT_TRUE(link) << link.message();
  dds_qos_t *qs = dds::qos_state();
  EXPECT_LT(dds_create_writer(link->participant, link->state, qs, nullptr), 0)
      << "a writer of fb_variable_state, which the viewer's permissions lack";
  dds_delete_qos(qs);
  dds_delete(link->participant);
  auto pc_set = fbctl({"--security", member("pc")}, {"-b", robot.name(), "set", "Test/x", "5"});
  EXPECT_EQ(pc_set.rc, 0) << pc_set.err;
  EXPECT_EQ(num(br, "Test/x"), 5.0);
}

// A folder that is not a member's, or a member of another team, is told so in one line.
TEST_F(Secure, AMissingFileOrAnotherTeamIsOneLine) {
  auto none = fbctl({"--security", "/nonexistent"}, {"-b", robot.name(), "get", "Test/x"});
  EXPECT_NE(none.rc, 0);
  EXPECT_NE(none.err.find("no readable identity.pem"), std::string::npos) << none.err;
  BridgeProc pr(robot.name(), {"--security", member("robot"), "--publish", "*"});
  std::string other = "/tmp/" + unique_name("otherteam");
  ASSERT_EQ(
      run_capture({std::string(FB_SOURCE_DIR) + "/scripts/dds-security", other, "pc"}, 60s).rc, 0);
  auto outsider = fbctl({"--security", other + "/pc"}, {"-b", robot.name(), "get", "Test/x"});
  EXPECT_EQ(outsider.rc, 4) << "another team's member is a stranger: " << outsider.out;
  (void)run_capture({"rm", "-rf", other});
}
