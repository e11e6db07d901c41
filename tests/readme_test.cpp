// README's API example is the file that is built and run here, word for word.
#include "fb_test_util.hpp"

#include <fstream>
#include <sstream>

using namespace fbtest;

static std::string slurp(const std::string &p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(Readme, ApiExampleIsQuotedVerbatimAndRuns) {
  std::string readme = slurp(std::string(FB_SOURCE_DIR) + "/README.md");
  std::string example = slurp(std::string(FB_SOURCE_DIR) + "/shm_blackboard/examples/hello_blackboard.cpp");
  ASSERT_FALSE(example.empty());
  EXPECT_NE(readme.find(example), std::string::npos)
      << "README.md must quote shm_blackboard/examples/hello_blackboard.cpp verbatim";
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  char path[] = "/tmp/fbtest_hello_XXXXXX";
  int fd = mkstemp(path);
  std::vector<std::string> argv{bin("fb-hello"), fbd.name()};
  std::vector<char *> a;
  for (auto &s : argv) a.push_back(s.data());
  a.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, fd, 1);
  pid_t pid;
  ASSERT_EQ(posix_spawn(&pid, a[0], &fa, nullptr, a.data(), environ), 0);
  posix_spawn_file_actions_destroy(&fa);
  EXPECT_EQ(exit_code(wait_exit(pid)), 0);
  close(fd);
  std::string out = slurp(path);
  unlink(path);
  EXPECT_NE(out.find("Head/pan = 0.40 (seq 1)"), std::string::npos) << out;
}

TEST(Readme, DemoProgramRunsAgainstALiveFbd) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  pid_t pid = spawn({bin("fb-bbdemo"), fbd.name(), "1.5"});
  EXPECT_EQ(exit_code(wait_exit(pid)), 0);
  auto bb = fbd.attach();
  auto x = bb.get("BallPerception/x");
  ASSERT_TRUE(x.ok());
  EXPECT_GE(x->seq, 5u) << "BallPerception wrote at 10 Hz";
  EXPECT_TRUE(bb.get("HeadYaw/velocity").ok()) << "Head reacted to the link";
}
