// fb-bench: our figures beside the physical limits on the same machine, in one run.
//   fb-bench [--quick] [--json OUT] [--only CASE,...]
// Every figure states its method (clock, warm-up, samples). Benchmarks, never pass/fail tests.
#include <CLI/CLI.hpp>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <fcntl.h>
#include <linux/futex.h>
#include <sched.h>
#include <signal.h>
#include <sstream>
#include <sys/mman.h>
#include <sys/syscall.h>
#include <sys/utsname.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

#include <fb/blackboard.hpp>

#include "pingpong.hpp"

using namespace fbbench;
using namespace std::chrono_literals;

namespace {

int g_rounds = 20000, g_warmup = 2000;

std::int64_t now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void pin(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu % int(std::thread::hardware_concurrency()), &set);
  sched_setaffinity(0, sizeof set, &set);
}

void futex_wait(std::atomic<std::uint32_t> *w, std::uint32_t v) {
  syscall(SYS_futex, reinterpret_cast<std::uint32_t *>(w), FUTEX_WAIT, v, nullptr, nullptr, 0);
}
void futex_wake(std::atomic<std::uint32_t> *w) {
  syscall(SYS_futex, reinterpret_cast<std::uint32_t *>(w), FUTEX_WAKE, 1, nullptr, nullptr, 0);
}

std::string kMethodRtt() {
  return "CLOCK_MONOTONIC around each round trip in the pinger; " + std::to_string(g_warmup) +
         " warm-up rounds, " + std::to_string(g_rounds) +
         " timed; pinger on cpu0, echo process on cpu1";
}

// --- limits: a shared cache line, spinning or futex ------------------------------------------

struct alignas(64) Line {
  std::atomic<std::uint32_t> ping{0};
  char pad[60];
  std::atomic<std::uint32_t> pong{0};
};

Stats limit_pingpong(bool futex) {
  void *m = mmap(nullptr, 4096, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  auto *l = new (m) Line{};
  const std::uint32_t total = std::uint32_t(g_rounds + g_warmup);
  pid_t echo = fork();
  if (echo == 0) {
    pin(1);
    for (std::uint32_t k = 1; k <= total; ++k) {
      if (futex) {
        while (l->ping.load(std::memory_order_acquire) != k) futex_wait(&l->ping, k - 1);
        l->pong.store(k, std::memory_order_release);
        futex_wake(&l->pong);
      } else {
        while (l->ping.load(std::memory_order_acquire) != k) __builtin_ia32_pause();
        l->pong.store(k, std::memory_order_release);
      }
    }
    _exit(0);
  }
  pin(0);
  std::vector<double> rtt;
  rtt.reserve(std::size_t(g_rounds));
  for (std::uint32_t k = 1; k <= total; ++k) {
    std::int64_t t0 = now_ns();
    l->ping.store(k, std::memory_order_release);
    if (futex) {
      futex_wake(&l->ping);
      while (l->pong.load(std::memory_order_acquire) != k) futex_wait(&l->pong, k - 1);
    } else {
      while (l->pong.load(std::memory_order_acquire) != k) __builtin_ia32_pause();
    }
    std::int64_t t1 = now_ns();
    if (k > std::uint32_t(g_warmup)) rtt.push_back(double(t1 - t0) / 1000.0);
  }
  waitpid(echo, nullptr, 0);
  munmap(m, 4096);
  return summarize(rtt, "pingpong_8B", futex ? "limit-futex" : "limit-spin", "us", kMethodRtt());
}

// --- ours -----------------------------------------------------------------------------------

struct FbdProc {
  std::string name;
  pid_t pid = -1;
  explicit FbdProc(const std::string &bin_dir, std::vector<std::string> extra = {}) {
    name = "bench_" + std::to_string(getpid());
    pid = fork();
    if (pid == 0) {
      std::vector<std::string> argv{bin_dir + "/fbd", "--name", name};
      argv.insert(argv.end(), extra.begin(), extra.end());
      std::vector<char *> a;
      for (auto &s : argv) a.push_back(s.data());
      a.push_back(nullptr);
      int devnull = open("/dev/null", O_WRONLY);
      dup2(devnull, 2);
      execv(a[0], a.data());
      _exit(127);
    }
    for (int i = 0; i < 5000; ++i) {
      if (fb::Blackboard::attach(name, "probe")) return;
      std::this_thread::sleep_for(1ms);
    }
    std::fprintf(stderr, "fb-bench: fbd did not start\n");
    std::exit(1);
  }
  ~FbdProc() {
    kill(pid, SIGTERM);
    waitpid(pid, nullptr, 0);
  }
};

Stats fb_pingpong(const std::string &bb_name, fb::WaitMode mode) {
  const char *label = mode == fb::WaitMode::block  ? "fb-blocking"
                      : mode == fb::WaitMode::spin ? "fb-spin"
                                                   : "fb-adaptive";
  {
    auto bb = fb::Blackboard::attach(bb_name, "setup").value();
    (void)bb.remove("Ping/x");
    (void)bb.remove("Pong/x");
    (void)bb.declare("Ping/x", fb::Type::int64);
    (void)bb.declare("Pong/x", fb::Type::int64);
  }
  const std::int64_t total = g_rounds + g_warmup;
  fb::OnChange policy{fb::Trigger::on_write, 0, mode, 50};
  int ready[2];
  if (pipe(ready) != 0) std::exit(1);
  pid_t echo = fork();
  if (echo == 0) {
    pin(1);
    auto bb = fb::Blackboard::attach(bb_name, "echo").value();
    auto ping = bb.find("Ping/x").value(), pong = bb.find("Pong/x").value();
    auto sub = bb.subscribe(ping, policy).value();
    char c = 1;
    if (write(ready[1], &c, 1) != 1) _exit(1);
    for (std::int64_t k = 1; k <= total; ++k) {
      while (bb.read_as<std::int64_t>(ping)->value != k) (void)sub.wait();
      (void)bb.write(pong, k);
    }
    _exit(0);
  }
  pin(0);
  auto bb = fb::Blackboard::attach(bb_name, "pinger").value();
  auto ping = bb.find("Ping/x").value(), pong = bb.find("Pong/x").value();
  auto sub = bb.subscribe(pong, policy).value();
  char c;
  if (read(ready[0], &c, 1) != 1) std::exit(1);
  std::vector<double> rtt;
  rtt.reserve(std::size_t(g_rounds));
  for (std::int64_t k = 1; k <= total; ++k) {
    std::int64_t t0 = now_ns();
    (void)bb.write(ping, k);
    while (bb.read_as<std::int64_t>(pong)->value != k) (void)sub.wait();
    std::int64_t t1 = now_ns();
    if (k > g_warmup) rtt.push_back(double(t1 - t0) / 1000.0);
  }
  waitpid(echo, nullptr, 0);
  close(ready[0]);
  close(ready[1]);
  return summarize(rtt, "pingpong_8B", label, "us",
                   kMethodRtt() + "; write Ping/x, subscription wake, read, write Pong/x");
}

// Scalar read / write cost: batches of 10^5 operations timed with CLOCK_MONOTONIC, one batch
// figure per sample (ns per operation); 50 batches after 5 warm-up batches.
std::vector<Stats> fb_scalar(const std::string &bb_name, bool contended) {
  auto bb = fb::Blackboard::attach(bb_name, "scalar").value();
  auto h = bb.declare("Bench/scalar", fb::Type::float64).value();
  auto other = bb.declare("Bench/other", fb::Type::float64).value();
  (void)bb.write(h, 1.0);
  pid_t noise = -1;
  if (contended) {
    noise = fork();
    if (noise == 0) { // a writer on the other core, hammering the same variable
      pin(1);
      auto b = fb::Blackboard::attach(bb_name, "noise").value();
      auto x = b.find("Bench/scalar").value();
      for (double v = 0;; v += 1) (void)b.write(x, v);
    }
  }
  pin(0);
  const int kOps = 100000, kBatches = contended ? 20 : 50, kWarm = 5;
  std::vector<double> rd, wr;
  volatile double sink = 0;
  for (int b = 0; b < kBatches + kWarm; ++b) {
    std::int64_t t0 = now_ns();
    for (int i = 0; i < kOps; ++i) sink = sink + bb.read_as<double>(h)->value;
    std::int64_t t1 = now_ns();
    for (int i = 0; i < kOps; ++i) (void)bb.write(contended ? h : other, double(i));
    std::int64_t t2 = now_ns();
    if (b >= kWarm) {
      rd.push_back(double(t1 - t0) / kOps);
      wr.push_back(double(t2 - t1) / kOps);
    }
  }
  if (noise > 0) {
    kill(noise, SIGKILL);
    waitpid(noise, nullptr, 0);
  }
  std::string m = "batches of 100000 ops timed with CLOCK_MONOTONIC, " + std::to_string(kWarm) +
                  " warm-up batches; figure = ns per op per batch; " +
                  (contended ? "another process writing the same variable on cpu1"
                             : "no other activity");
  std::string sys = contended ? "fb-contended" : "fb";
  return {summarize(rd, "read_scalar", sys, "ns", "read_as<double> by handle; " + m),
          summarize(wr, "write_scalar", sys, "ns",
                    std::string("write(double) by handle, no subscriber; ") + m)};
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
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o;
}

} // namespace

int main(int argc, char **argv) {
  CLI::App app{"fb-bench: followball benchmarks beside the physical limits"};
  bool quick = false;
  std::string json_out, only;
  app.add_flag("--quick", quick, "few samples: only checks that every case runs");
  app.add_option("--json", json_out, "write the rows as JSON here");
  app.add_option("--only", only, "comma-separated systems or cases to run");
  CLI11_PARSE(app, argc, argv);
  if (quick) {
    g_rounds = 500;
    g_warmup = 100;
  }
  std::string bin_dir;
  {
    char buf[4096];
    ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
    buf[n > 0 ? n : 0] = 0;
    bin_dir = std::string(buf).substr(0, std::string(buf).rfind('/'));
  }
  auto want = [&](const std::string &what) {
    if (only.empty()) return true;
    std::stringstream ss(only);
    std::string item;
    while (std::getline(ss, item, ','))
      if (what.find(item) != std::string::npos) return true;
    return false;
  };
  std::vector<Stats> rows;
  auto add = [&](Stats s) {
    std::printf("%-14s %-16s p50 %9.3f  p90 %9.3f  p99 %9.3f  max %10.3f %s  (n=%zu)\n",
                s.case_name.c_str(), s.system.c_str(), s.p50, s.p90, s.p99, s.max, s.unit.c_str(),
                s.n);
    std::fflush(stdout);
    rows.push_back(std::move(s));
  };
  std::printf("machine: %s\n", machine().c_str());
  if (want("limit-spin")) add(limit_pingpong(false));
  if (want("limit-futex")) add(limit_pingpong(true));
  {
    FbdProc fbd(bin_dir);
    if (want("fb-blocking")) add(fb_pingpong(fbd.name, fb::WaitMode::block));
    if (want("fb-spin")) add(fb_pingpong(fbd.name, fb::WaitMode::spin));
    if (want("fb-adaptive")) add(fb_pingpong(fbd.name, fb::WaitMode::adaptive));
    if (want("scalar"))
      for (bool c : {false, true})
        for (auto &s : fb_scalar(fbd.name, c)) add(s);
  }
  if (!json_out.empty()) {
    std::ofstream o(json_out);
    o << "{\n  \"machine\": \"" << json_escape(machine()) << "\",\n  \"quick\": "
      << (quick ? "true" : "false") << ",\n  \"rows\": [\n";
    for (std::size_t i = 0; i < rows.size(); ++i) {
      auto &r = rows[i];
      const char *u = r.unit == "ns" ? "ns" : "us";
      char buf[1024];
      std::snprintf(buf, sizeof buf,
                    "    {\"case\": \"%s\", \"system\": \"%s\", \"p50_%s\": %.4f, \"p90_%s\": %.4f, "
                    "\"p99_%s\": %.4f, \"max_%s\": %.4f, \"mean_%s\": %.4f, \"n\": %zu, "
                    "\"method\": \"%s\"}%s\n",
                    r.case_name.c_str(), r.system.c_str(), u, r.p50, u, r.p90, u, r.p99, u, r.max,
                    u, r.mean, r.n, json_escape(r.method).c_str(), i + 1 < rows.size() ? "," : "");
      o << buf;
    }
    o << "  ]\n}\n";
  }
  return 0;
}
