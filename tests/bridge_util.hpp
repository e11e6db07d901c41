// What the bridge tests share: an fb-bridge process with its log, a DDS domain per test process
// (tests run in parallel without hearing each other), and reading a blackboard in one call.
#pragma once

#include <cmath>
#include <fcntl.h>
#include <string>
#include <vector>

#include "fb_test_util.hpp"

namespace fbtest {

inline std::string domain() {
  return std::to_string(10 + getpid() % 200);
}

// An fb-bridge process; its stderr goes to a log shown when a test fails.
class BridgeProc {
public:
  BridgeProc(const std::string &bb, std::vector<std::string> args)
      : log_("/tmp/" + unique_name("bridgelog") + ".txt") {
    std::vector<std::string> argv{bin("fb-bridge"), "-b", bb, "--loopback", "--domain", domain()};
    argv.insert(argv.end(), args.begin(), args.end());
    int fd = open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    pid_ = spawn(argv, fd);
    close(fd);
  }
  ~BridgeProc() {
    stop();
    unlink(log_.c_str());
  }
  void stop(int sig = SIGTERM) {
    if (pid_ <= 0)
      return;
    kill(pid_, sig);
    if (wait_exit(pid_) == -1) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    pid_ = -1;
  }
  std::string log() const { return slurp_file(log_); }
  pid_t pid() const { return pid_; }

private:
  std::string log_;
  pid_t pid_ = -1;
};

inline double num(fb::Blackboard &bb, const std::string &n) {
  auto s = bb.get(n);
  if (!s || !s->seq)
    return NAN;
  if (auto *d = std::get_if<double>(&s->value))
    return *d;
  if (auto *i = std::get_if<std::int64_t>(&s->value))
    return double(*i);
  return NAN;
}

inline std::string str(fb::Blackboard &bb, const std::string &n) {
  auto s = bb.get(n);
  return s && s->seq ? fb::to_string(s->value) : "";
}

} // namespace fbtest
