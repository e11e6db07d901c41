// The peers, separate executables (their own processes), one result line each: iceoryx (with its
// RouDi, started here) and Cyclone DDS, on the same work as ours.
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

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "bench.hpp"
#include "fb/nao/camera.hpp"
#include "pingpong.hpp"
#include "render.hpp"

namespace fbbench {
using namespace std::chrono_literals;

static std::optional<Stats> run_peer(const std::vector<std::string> &argv,
                                     const std::string &case_name, const std::string &system,
                                     const std::string &method) {
  std::string cmd;
  for (auto &a : argv)
    cmd += "'" + a + "' ";
  cmd += "2>/dev/null";
  FILE *f = popen(cmd.c_str(), "r");
  if (!f)
    return std::nullopt;
  char line[512] = {};
  bool got = std::fgets(line, sizeof line, f) != nullptr;
  int rc = pclose(f);
  Stats s;
  if (!got || rc != 0 ||
      std::sscanf(line, "%lf %lf %lf %lf %lf %zu", &s.p50, &s.p90, &s.p99, &s.max, &s.mean, &s.n) !=
          6) {
    std::fprintf(stderr, "fb-bench: %s failed (rc %d)\n", system.c_str(), rc);
    return std::nullopt;
  }
  s.case_name = case_name;
  s.system = system;
  s.unit = "us";
  s.method = method;
  return s;
}

// RouDi for the iceoryx peer: started and stopped here, with pools for the payload sweep.
namespace {
struct Roudi {
  pid_t pid = -1;
  std::string cfg = "/tmp/fb-bench-roudi.toml";
  Roudi() {
    std::ofstream c(cfg);
    c << "[general]\nversion = 1\n[[segment]]\n"
         "[[segment.mempool]]\nsize = 128\ncount = 2000\n"
         "[[segment.mempool]]\nsize = 1152\ncount = 64\n"
         "[[segment.mempool]]\nsize = 65664\ncount = 32\n"
         "[[segment.mempool]]\nsize = 921728\ncount = 16\n"
         "[[segment.mempool]]\nsize = 4194432\ncount = 8\n";
    c.close();
    pid = fork();
    if (pid == 0) {
      int devnull = open("/dev/null", O_WRONLY);
      dup2(devnull, 1);
      dup2(devnull, 2);
      execlp("iox-roudi", "iox-roudi", "-c", cfg.c_str(), "-m", "off", "-l", "off", nullptr);
      _exit(127);
    }
    // RouDi is ready when its management segment exists.
    for (int i = 0; i < 5000 && access("/dev/shm/iceoryx_mgmt", F_OK) != 0; ++i)
      std::this_thread::sleep_for(1ms);
  }
  ~Roudi() {
    if (pid > 0) {
      kill(pid, SIGTERM);
      waitpid(pid, nullptr, 0);
    }
    unlink(cfg.c_str());
  }
};
} // namespace

void peer_cases(Bench &b) {
  const std::string &bin_dir = b.bin_dir;
  std::string rounds = std::to_string(g_rounds), warm = std::to_string(g_warmup);
  if ((b.want("iceoryx") || b.want("pingpong") || b.want("payload")) &&
      exists(bin_dir + "/fb-bench-iceoryx")) {
    Roudi roudi;
    std::string m = method_rtt() + "; iceoryx 2.0.3 untyped pub/sub, loan+publish, take+release, "
                                   "queue 1; RouDi started by fb-bench";
    for (const char *mode : {"waitset", "spin"})
      if (b.want("iceoryx") || b.want("pingpong"))
        if (auto r = run_peer({bin_dir + "/fb-bench-iceoryx", mode, rounds, warm, "8"},
                              "pingpong_8B", std::string("iceoryx-") + mode, m + " (" + mode + ")"))
          b.add(*r);
    if (b.want("payload") || b.want("iceoryx"))
      for (auto n : kPayloads)
        if (auto r = run_peer(
                {bin_dir + "/fb-bench-iceoryx", "waitset", rounds, warm, std::to_string(n)},
                "payload_" + std::to_string(n), "iceoryx-loan", m + "; N-byte loan, 8 B written"))
          b.add(*r);
  }
  if ((b.want("cyclonedds") || b.want("pingpong")) && exists(bin_dir + "/fb-bench-cyclonedds"))
    if (auto r = run_peer(
            {bin_dir + "/fb-bench-cyclonedds", rounds, warm, "8"}, "pingpong_8B", "cyclonedds",
            method_rtt() + "; Cyclone DDS 0.10 C API on loopback, reliable keep-last-1, "
                           "waitset wake-up"))
      b.add(*r);
  // Cyclone's own ddsperf on the bridges' loopback config: the real Cyclone limit (our C peer
  // above is slower than it, so a ratio to ours alone flattered the bridge).
  if ((b.want("cyclonedds") || b.want("pingpong")) && exists("/usr/bin/ddsperf"))
    if (auto r = run_peer(
            {std::string(FB_SOURCE_DIR) + "/bench/peers/ddsperf_pp.sh", b.quick ? "2" : "10",
             std::string(FB_SOURCE_DIR) + "/daemon/bridge/loopback.xml"},
            "pingpong_8B", "cyclonedds-ddsperf",
            "Cyclone DDS 0.10's ddsperf: `ping waitset` / `pong waitset`, two "
            "processes, daemon/bridge/loopback.xml, 12-byte samples; the median of its "
            "one-second reports"))
      b.add(*r);
}

} // namespace fbbench
