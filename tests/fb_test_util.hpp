// Test support: a real fbd per test (unique name, so tests run in parallel), child processes, and
// condition waits with deadlines (never a bare sleep as synchronisation).
#pragma once

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <functional>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

#include "fb/activation.hpp"
#include "fb/blackboard.hpp"
#include "fb/os.hpp"

extern char **environ;

namespace fbtest {

using namespace std::chrono_literals;

inline std::string bin(const std::string &name) {
  return std::string(FB_BIN_DIR) + "/" + name;
}

inline std::string unique_name(const char *tag = "t") {
  static std::atomic<int> n{0};
  const auto *info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string t = info ? info->name() : "x";
  for (auto &c : t)
    if (!isalnum(static_cast<unsigned char>(c)))
      c = '_';
  return std::string(tag) + "_" + t.substr(0, 24) + "_" + std::to_string(getpid()) + "_" +
         std::to_string(n++);
}

// Polls cond until true or the deadline; returns cond's final value.
inline bool eventually(const std::function<bool()> &cond,
                       std::chrono::milliseconds limit = std::chrono::milliseconds(10000)) {
  auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (cond())
      return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return cond();
}

using fb::spawn;
// The tests' shorthand: the child's stderr to stderr_fd (a capture file).
inline pid_t spawn(const std::vector<std::string> &argv, int stderr_fd) {
  return fb::spawn(argv, {.stderr_fd = stderr_fd});
}

// Waits for pid to exit; returns its wait status, or -1 if still running at the deadline.
inline int wait_exit(pid_t pid,
                     std::chrono::milliseconds limit = std::chrono::milliseconds(20000)) {
  int status = -1;
  bool done = eventually([&] { return waitpid(pid, &status, WNOHANG) == pid; }, limit);
  return done ? status : -1;
}

// Runs a command to its end, capturing stdout and stderr: {exit code (-1 if still running at the
// deadline, then killed), out, err}.
struct Captured {
  int rc = -1;
  std::string out, err;
};
inline std::string slurp_file(const std::string &p) {
  std::FILE *f = std::fopen(p.c_str(), "rb");
  std::string s;
  if (!f)
    return s;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;)
    s.append(buf, n);
  std::fclose(f);
  return s;
}
inline Captured run_capture(const std::vector<std::string> &argv,
                            std::chrono::milliseconds limit = std::chrono::milliseconds(20000)) {
  char o[] = "/tmp/fbtest_out_XXXXXX", e[] = "/tmp/fbtest_err_XXXXXX";
  int fo = mkstemp(o), fe = mkstemp(e);
  Captured r;
  if (pid_t pid = fb::spawn(argv, {.stdout_fd = fo, .stderr_fd = fe}); pid > 0) {
    int st = wait_exit(pid, limit);
    if (st == -1) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    } else {
      r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    }
  }
  close(fo);
  close(fe);
  r.out = slurp_file(o);
  r.err = slurp_file(e);
  unlink(o);
  unlink(e);
  return r;
}

// A real fbd process on a unique blackboard name.
class Fbd {
public:
  explicit Fbd(std::vector<std::string> extra = {}, std::string name = unique_name("bb"))
      : name_(std::move(name)) {
    std::vector<std::string> argv{bin("fbd"), "--name", name_};
    argv.insert(argv.end(), extra.begin(), extra.end());
    pid_ = spawn(argv);
    ready_ = eventually([&] { return fb::Blackboard::attach(name_, "probe").ok(); });
  }
  ~Fbd() { stop(); }
  Fbd(const Fbd &) = delete;
  Fbd &operator=(const Fbd &) = delete;

  bool ready() const { return ready_; }
  const std::string &name() const { return name_; }
  pid_t pid() const { return pid_; }
  // SIGTERM and wait; returns the exit status.
  int stop(int sig = SIGTERM) {
    if (pid_ <= 0)
      return 0;
    kill(pid_, sig);
    int st = wait_exit(pid_);
    if (st == -1) {
      kill(pid_, SIGKILL);
      waitpid(pid_, &st, 0);
    }
    pid_ = -1;
    return st;
  }
  fb::Blackboard attach(const char *proc = "test") const {
    auto b = fb::Blackboard::attach(name_, proc);
    if (!b)
      throw std::runtime_error(b.message());
    return std::move(*b);
  }

private:
  std::string name_;
  pid_t pid_ = -1;
  bool ready_ = false;
};

// A SIGKILLed fbd leaves its segment and lock file (by design: the next fbd of the name replaces
// them), and a test's name never comes again: a test that kills one removes them, or test runs
// fill /dev/shm (the log ring's wake-up test had left 48 of 18 MiB).
inline void remove_segment(const std::string &name) {
  for (const char *tail : {"", ".lock"})
    unlink(("/dev/shm/fb." + name + tail).c_str());
}
// ... at scope exit.
struct RemoveSegment {
  std::string name;
  ~RemoveSegment() { remove_segment(name); }
};

// Runs fn in a forked child process; the child's exit code is fn's return value. Call it before
// the parent starts threads; the child must attach on its own.
inline pid_t fork_child(const std::function<int()> &fn) {
  pid_t pid = fork();
  if (pid == 0) {
    int rc = 99;
    try {
      rc = fn();
    } catch (...) {
      rc = 98;
    }
    _exit(rc);
  }
  return pid;
}

// A child process that is SIGTERMed (SIGKILLed if it ignores that) and reaped at scope exit.
struct Child {
  pid_t pid = -1;
  Child() = default;
  explicit Child(const std::vector<std::string> &argv, int stderr_fd = -1)
      : pid(spawn(argv, stderr_fd)) {}
  Child(Child &&o) noexcept : pid(o.pid) { o.pid = -1; }
  Child &operator=(Child &&o) noexcept {
    std::swap(pid, o.pid);
    return *this;
  }
  ~Child() { stop(); }
  // Sends sig and waits; the wait status (-1 if it had to be killed or was not running).
  int stop(int sig = SIGTERM) {
    if (pid <= 0)
      return -1;
    kill(pid, sig);
    int st = wait_exit(pid);
    if (st == -1) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
    pid = -1;
    return st;
  }
  // Waits for it to exit on its own; the wait status, or -1 at the deadline (still running).
  int wait(std::chrono::milliseconds limit = std::chrono::milliseconds(60000)) {
    int st = wait_exit(pid, limit);
    if (st != -1)
      pid = -1;
    return st;
  }
};

inline int exit_code(int status) {
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

} // namespace fbtest
