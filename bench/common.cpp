// What every case shares: the run, the processes a case starts, the machine line.
#include <CLI/CLI.hpp>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <functional>
#include <linux/futex.h>
#include <optional>
#include <sched.h>
#include <signal.h>
#include <sstream>
#include <sys/mman.h>
#include <sys/syscall.h>
#include <sys/utsname.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

#include <fb/activation.hpp>
#include <fb/blackboard.hpp>
#include <fb/os.hpp>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "bench.hpp"
#include "fb/nao/camera.hpp"
#include "launch_file.hpp"
#include "pingpong.hpp"
#include "render.hpp"

namespace fbbench {
using namespace std::chrono_literals;

int g_rounds = 20000, g_warmup = 2000;

std::string method_rtt() {
  return "CLOCK_MONOTONIC around each round trip in the pinger; " + std::to_string(g_warmup) +
         " warm-up rounds, " + std::to_string(g_rounds) +
         " timed; pinger on cpu0, echo process on cpu1";
}

// What a shell command prints on stdout ("" if it cannot run).
std::string run_out(const std::string &cmd) {
  std::string out;
  if (FILE *p = popen(cmd.c_str(), "r")) {
    char b[4096];
    for (std::size_t n; (n = std::fread(b, 1, sizeof b, p)) > 0;)
      out.append(b, n);
    pclose(p);
  }
  return out;
}

std::string followball_launch_file(const std::string &tag, bool external_clock, bool activate) {
  std::string toml = "/tmp/fb_bench_" + tag + "_" + std::to_string(getpid()) + ".toml";
  std::ofstream(toml) << fb::launch::write_launch(
      fb::launch::followball_tree(external_clock, activate));
  return toml;
}

bool exists(const std::string &p) {
  return access(p.c_str(), X_OK) == 0;
}

std::string machine() {
  utsname u{};
  uname(&u);
  std::ifstream f("/proc/cpuinfo");
  std::string line, model = "?";
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  return model + ", " + std::to_string(std::thread::hardware_concurrency()) + " cpus, Linux " +
         u.release;
}

std::string json_escape(const std::string &s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\')
      o += '\\';
    o += c;
  }
  return o;
}

FbdProc::FbdProc(const std::string &bin_dir, std::vector<std::string> extra,
                 const std::string &tag) {
  name = "bench_" + std::to_string(getpid()) + tag;
  std::vector<std::string> argv{bin_dir + "/fbd", "--name", name};
  argv.insert(argv.end(), extra.begin(), extra.end());
  // SIGTERM when fb-bench dies however it dies: an fbd left behind keeps its segment and ctest's
  // output pipe (a crashed quick run then hung until ctest's timeout).
  pid = fb::spawn(argv, {.death_signal = SIGTERM, .stderr_to = "/dev/null"});
  for (int i = 0; i < 5000; ++i) { // polls fbd's start-up; the case starts after it
    if (fb::Blackboard::attach(name, "probe"))
      return;
    std::this_thread::sleep_for(1ms);
  }
  std::fprintf(stderr, "fb-bench: fbd did not start\n");
  std::exit(1);
}

FbdProc::~FbdProc() {
  kill(pid, SIGTERM);
  waitpid(pid, nullptr, 0);
}

Proc::Proc(const std::vector<std::string> &argv)
    : pid(fb::spawn(argv, {.death_signal = SIGTERM, .stderr_to = "/dev/null"})) {}

Proc::~Proc() {
  kill(pid, SIGTERM);
  waitpid(pid, nullptr, 0);
}

double Proc::cpu_s() const { // utime + stime from /proc
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  auto close = s.rfind(')');
  if (close == std::string::npos)
    return 0;
  std::istringstream in(s.substr(close + 2));
  std::string x;
  unsigned long long ut = 0, st = 0;
  for (int i = 3; i <= 15 && in >> x; ++i) {
    if (i == 14)
      ut = std::stoull(x);
    if (i == 15)
      st = std::stoull(x);
  }
  return double(ut + st) / double(sysconf(_SC_CLK_TCK));
}

bool Bench::want(const std::string &what) const {
  if (only.empty())
    return true;
  std::stringstream ss(only);
  std::string item;
  while (std::getline(ss, item, ','))
    if (what.find(item) != std::string::npos)
      return true;
  return false;
}

void Bench::add(Stats s) {
  std::printf("%-20s %-18s p50 %9.3f  p90 %9.3f  p99 %9.3f  max %10.3f %s  (n=%zu)\n",
              s.case_name.c_str(), s.system.c_str(), s.p50, s.p90, s.p99, s.max, s.unit.c_str(),
              s.n);
  std::fflush(stdout);
  rows.push_back(std::move(s));
}

} // namespace fbbench
