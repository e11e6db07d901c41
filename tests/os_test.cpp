// fb/os.hpp, the one spawn, self-path and clock: with real children.
#include <gtest/gtest.h>

#include <chrono>
#include <fcntl.h>
#include <fstream>
#include <sys/wait.h>
#include <thread>

#include "fb/os.hpp"
#include "fb_test_util.hpp"

namespace {

using namespace fbtest;

int exit_code(pid_t pid) {
  int st = 0;
  if (waitpid(pid, &st, 0) != pid)
    return -1;
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

TEST(Os, SelfDirIsTheFolderOfThisExecutable) {
  EXPECT_EQ(fb::self_dir(), std::string(FB_BIN_DIR));
}

TEST(Os, TheMonotonicClockIsSteadyClocks) {
  auto a = std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
               .count();
  auto b = fb::mono_ns();
  EXPECT_GE(b, a);
  EXPECT_LT(b - a, 1'000'000'000) << "the same clock, read twice";
}

TEST(Os, AChildGetsItsOutputWhereAskedAndCannotExecIs127) {
  std::string err = "/tmp/" + unique_name("os_err");
  int fds[2];
  ASSERT_EQ(pipe2(fds, O_CLOEXEC), 0);
  pid_t pid = fb::spawn({"/bin/sh", "-c", "echo out; echo err >&2"},
                        {.stdout_fd = fds[1], .stderr_to = err});
  close(fds[1]);
  ASSERT_GT(pid, 0);
  char buf[64] = {};
  EXPECT_EQ(read(fds[0], buf, sizeof buf - 1), 4);
  close(fds[0]);
  EXPECT_STREQ(buf, "out\n");
  EXPECT_EQ(exit_code(pid), 0);
  std::ifstream f(err);
  std::string line;
  std::getline(f, line);
  EXPECT_EQ(line, "err");
  unlink(err.c_str());
  EXPECT_EQ(exit_code(fb::spawn({"/nonexistent/fb-nothing"})), 127);
  EXPECT_EQ(fb::spawn({"/bin/true"}, {.stderr_to = "/nonexistent/dir/log"}), -1)
      << "a log that cannot be opened: no child";
  EXPECT_EQ(fb::spawn({}), -1);
}

TEST(Os, AChildCanLeadItsOwnGroup) {
  pid_t pid = fb::spawn({"/bin/sleep", "60"}, {.own_group = true});
  ASSERT_GT(pid, 0);
  EXPECT_EQ(getpgid(pid), pid) << "set on our side of the fork too: true at once";
  kill(-pid, SIGKILL); // the group as a whole
  EXPECT_EQ(exit_code(pid), 128 + SIGKILL);
}

TEST(Os, AChildDiesWithTheThreadThatSpawnedIt) {
  pid_t pid = -1;
  // The spawning thread ends once the child has exec'd (so it asked for the signal before: a
  // thread that ends before the child's prctl() leaves it nothing to follow); the child would
  // sleep a minute.
  std::thread([&] {
    pid = fb::spawn({"/bin/sleep", "60"}, {.death_signal = SIGKILL});
    EXPECT_TRUE(eventually([&] {
      std::ifstream comm("/proc/" + std::to_string(pid) + "/comm");
      std::string c;
      return std::getline(comm, c) && c == "sleep";
    }));
  }).join();
  ASSERT_GT(pid, 0);
  int st = wait_exit(pid, std::chrono::milliseconds(5000));
  ASSERT_NE(st, -1) << "still running after 5 s: no death signal";
  EXPECT_TRUE(WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL);
}

} // namespace
