// fb-bench: our figures beside the physical limits on the same machine, in one run.
//   fb-bench [--quick] [--json OUT] [--only CASE,...]
// Every figure states its method (clock, warm-up, samples). Benchmarks, never pass/fail tests.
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

#include "../components/followball/ball_detector.hpp"
#include "fb/nao/camera.hpp"
#include "pingpong.hpp"
#include "render.hpp"

using namespace fbbench;
using namespace std::chrono_literals;

namespace {

int g_rounds = 20000, g_warmup = 2000;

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
        while (l->ping.load(std::memory_order_acquire) != k)
          futex_wait(&l->ping, k - 1);
        l->pong.store(k, std::memory_order_release);
        futex_wake(&l->pong);
      } else {
        while (l->ping.load(std::memory_order_acquire) != k)
          __builtin_ia32_pause();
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
      while (l->pong.load(std::memory_order_acquire) != k)
        futex_wait(&l->pong, k - 1);
    } else {
      while (l->pong.load(std::memory_order_acquire) != k)
        __builtin_ia32_pause();
    }
    std::int64_t t1 = now_ns();
    if (k > std::uint32_t(g_warmup))
      rtt.push_back(double(t1 - t0) / 1000.0);
  }
  waitpid(echo, nullptr, 0);
  munmap(m, 4096);
  return summarize(rtt, "pingpong_8B", futex ? "limit-futex" : "limit-spin", "us", kMethodRtt());
}

// --- ours -----------------------------------------------------------------------------------

struct FbdProc {
  std::string name;
  pid_t pid = -1;
  explicit FbdProc(const std::string &bin_dir, std::vector<std::string> extra = {},
                   const std::string &tag = "") {
    name = "bench_" + std::to_string(getpid()) + tag;
    pid = fork();
    if (pid == 0) {
      std::vector<std::string> argv{bin_dir + "/fbd", "--name", name};
      argv.insert(argv.end(), extra.begin(), extra.end());
      std::vector<char *> a;
      for (auto &s : argv)
        a.push_back(s.data());
      a.push_back(nullptr);
      int devnull = open("/dev/null", O_WRONLY);
      dup2(devnull, 2);
      execv(a[0], a.data());
      _exit(127);
    }
    for (int i = 0; i < 5000; ++i) {
      if (fb::Blackboard::attach(name, "probe"))
        return;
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
  if (pipe(ready) != 0)
    std::exit(1);
  pid_t echo = fork();
  if (echo == 0) {
    pin(1);
    auto bb = fb::Blackboard::attach(bb_name, "echo").value();
    auto ping = bb.find("Ping/x").value(), pong = bb.find("Pong/x").value();
    auto sub = bb.subscribe(ping, policy).value();
    char c = 1;
    if (write(ready[1], &c, 1) != 1)
      _exit(1);
    for (std::int64_t k = 1; k <= total; ++k) {
      while (bb.read_as<std::int64_t>(ping)->value != k)
        (void)sub.wait();
      (void)bb.write(pong, k);
    }
    _exit(0);
  }
  pin(0);
  auto bb = fb::Blackboard::attach(bb_name, "pinger").value();
  auto ping = bb.find("Ping/x").value(), pong = bb.find("Pong/x").value();
  auto sub = bb.subscribe(pong, policy).value();
  char c;
  if (read(ready[0], &c, 1) != 1)
    std::exit(1);
  std::vector<double> rtt;
  rtt.reserve(std::size_t(g_rounds));
  for (std::int64_t k = 1; k <= total; ++k) {
    std::int64_t t0 = now_ns();
    (void)bb.write(ping, k);
    while (bb.read_as<std::int64_t>(pong)->value != k)
      (void)sub.wait();
    std::int64_t t1 = now_ns();
    if (k > g_warmup)
      rtt.push_back(double(t1 - t0) / 1000.0);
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
      for (double v = 0;; v += 1)
        (void)b.write(x, v);
    }
  }
  pin(0);
  const int kOps = 100000, kBatches = contended ? 20 : 50, kWarm = 5;
  std::vector<double> rd, wr;
  volatile double sink = 0;
  for (int b = 0; b < kBatches + kWarm; ++b) {
    std::int64_t t0 = now_ns();
    for (int i = 0; i < kOps; ++i)
      sink = sink + bb.read_as<double>(h)->value;
    std::int64_t t1 = now_ns();
    for (int i = 0; i < kOps; ++i)
      (void)bb.write(contended ? h : other, double(i));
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
  std::string m =
      "batches of 100000 ops timed with CLOCK_MONOTONIC, " + std::to_string(kWarm) +
      " warm-up batches; figure = ns per op per batch; " +
      (contended ? "another process writing the same variable on cpu1" : "no other activity");
  std::string sys = contended ? "fb-contended" : "fb";
  return {summarize(rd, "read_scalar", sys, "ns", "read_as<double> by handle; " + m),
          summarize(wr, "write_scalar", sys, "ns",
                    std::string("write(double) by handle, no subscriber; ") + m)};
}

// --- peers: separate executables (their own processes), one result line each ------------------

std::string g_bin_dir;

bool exists(const std::string &p) {
  return access(p.c_str(), X_OK) == 0;
}

std::optional<Stats> run_peer(const std::vector<std::string> &argv, const std::string &case_name,
                              const std::string &system, const std::string &method) {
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

// --- payload sweep: publish N bytes, the echo answers with an 8-byte scalar --------------------

const std::vector<std::size_t> kPayloads = {8, 1024, 65536, 640 * 480 * 3, 4u << 20};

Stats fb_payload(const std::string &bb_name, std::size_t bytes) {
  {
    auto bb = fb::Blackboard::attach(bb_name, "setup").value();
    (void)bb.remove("Frame/img");
    (void)bb.remove("Frame/ack");
    (void)bb.declare("Frame/img", fb::Type::blob);
    (void)bb.declare("Frame/ack", fb::Type::int64);
  }
  const std::int64_t total = g_rounds + g_warmup;
  int ready[2];
  if (pipe(ready) != 0)
    std::exit(1);
  pid_t echo = fork();
  if (echo == 0) {
    pin(1);
    auto bb = fb::Blackboard::attach(bb_name, "viewer").value();
    auto img = bb.find("Frame/img").value(), ack = bb.find("Frame/ack").value();
    auto sub = bb.subscribe(img).value();
    char c = 1;
    if (write(ready[1], &c, 1) != 1)
      _exit(1);
    for (std::int64_t k = 1; k <= total;) {
      (void)sub.wait();
      auto v = bb.view(img);
      if (!v)
        continue;
      std::int64_t got;
      std::memcpy(&got, v->data().data(), 8); // read in place
      if (got < k)
        continue;
      k = got + 1;
      (void)bb.write(ack, got);
    }
    _exit(0);
  }
  pin(0);
  auto bb = fb::Blackboard::attach(bb_name, "publisher").value();
  auto img = bb.find("Frame/img").value(), ack = bb.find("Frame/ack").value();
  auto sub = bb.subscribe(ack).value();
  char c;
  if (read(ready[0], &c, 1) != 1)
    std::exit(1);
  std::vector<double> rtt;
  for (std::int64_t k = 1; k <= total; ++k) {
    std::int64_t t0 = now_ns();
    auto l = bb.loan(img, bytes).value();
    std::memcpy(l.data().data(), &k, 8); // the frame is produced in place: no copy
    l.header().size = std::uint32_t(bytes);
    (void)bb.publish(std::move(l));
    while (bb.read_as<std::int64_t>(ack)->value != k)
      (void)sub.wait();
    std::int64_t t1 = now_ns();
    if (k > g_warmup)
      rtt.push_back(double(t1 - t0) / 1000.0);
  }
  waitpid(echo, nullptr, 0);
  close(ready[0]);
  close(ready[1]);
  return summarize(rtt, "payload_" + std::to_string(bytes), "fb-blob", "us",
                   kMethodRtt() + "; loan, write 8 B in place, publish; echo views it in place and "
                                  "answers with a scalar (blocking subscriptions)");
}

// The copy baseline: the same exchange where the payload is memcpy'd into shared memory and out
// again (what a copying transport pays), woken by raw futexes.
Stats memcpy_payload(std::size_t bytes) {
  std::size_t sz = 4096 + bytes;
  void *m = mmap(nullptr, sz, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  auto *l = new (m) Line{};
  auto *buf = static_cast<char *>(m) + 4096;
  const std::uint32_t total = std::uint32_t(g_rounds + g_warmup);
  pid_t echo = fork();
  if (echo == 0) {
    pin(1);
    std::vector<char> priv(bytes);
    for (std::uint32_t k = 1; k <= total; ++k) {
      while (l->ping.load(std::memory_order_acquire) != k)
        futex_wait(&l->ping, k - 1);
      std::memcpy(priv.data(), buf, bytes);
      l->pong.store(k, std::memory_order_release);
      futex_wake(&l->pong);
    }
    _exit(0);
  }
  pin(0);
  std::vector<char> src(bytes, 1);
  std::vector<double> rtt;
  for (std::uint32_t k = 1; k <= total; ++k) {
    std::int64_t t0 = now_ns();
    std::memcpy(buf, src.data(), bytes);
    l->ping.store(k, std::memory_order_release);
    futex_wake(&l->ping);
    while (l->pong.load(std::memory_order_acquire) != k)
      futex_wait(&l->pong, k - 1);
    std::int64_t t1 = now_ns();
    if (k > std::uint32_t(g_warmup))
      rtt.push_back(double(t1 - t0) / 1000.0);
  }
  waitpid(echo, nullptr, 0);
  munmap(m, sz);
  return summarize(rtt, "payload_" + std::to_string(bytes), "memcpy", "us",
                   kMethodRtt() + "; memcpy in and out of shared memory, raw futex wake-ups");
}

// --- fan-out: one writer, k blocked subscriber processes -------------------------------------

std::vector<Stats> fb_fanout(const std::string &bb_name, int k) {
  const int rounds = std::max(200, g_rounds / 20);
  {
    auto bb = fb::Blackboard::attach(bb_name, "setup").value();
    (void)bb.remove("Fan/x");
    (void)bb.declare("Fan/x", fb::Type::int64);
    for (int i = 0; i < k; ++i) {
      (void)bb.remove("Fan/lat/" + std::to_string(i));
      (void)bb.declare("Fan/lat/" + std::to_string(i), fb::Type::blob);
      (void)bb.remove("Fan/ready/" + std::to_string(i));
    }
  }
  std::vector<pid_t> kids;
  for (int i = 0; i < k; ++i) {
    pid_t p = fork();
    if (p == 0) {
      auto bb = fb::Blackboard::attach(bb_name, "fan").value();
      auto x = bb.find("Fan/x").value();
      auto out = bb.find("Fan/lat/" + std::to_string(i)).value();
      auto sub = bb.subscribe(x).value();
      (void)bb.set("Fan/ready/" + std::to_string(i), true);
      std::vector<double> lat(std::size_t(rounds), 0);
      std::int64_t seen = 0;
      while (seen < rounds) {
        if (!sub.wait(fb::after(20s)).value())
          break;
        auto r = bb.read_as<std::int64_t>(x).value();
        double l = double(bb.now_ns() - r.stamp_ns) / 1000.0;
        if (r.value > seen && r.value <= rounds)
          lat[std::size_t(r.value - 1)] = l;
        seen = r.value;
      }
      auto loan = bb.loan(out, lat.size() * sizeof(double)).value();
      std::memcpy(loan.data().data(), lat.data(), lat.size() * sizeof(double));
      loan.header().size = std::uint32_t(lat.size() * sizeof(double));
      (void)bb.publish(std::move(loan));
      _exit(0);
    }
    kids.push_back(p);
  }
  auto bb = fb::Blackboard::attach(bb_name, "fan-writer").value();
  for (int i = 0; i < k; ++i)
    (void)bb.wait_for_change("Fan/ready/" + std::to_string(i), 0, fb::after(30s));
  auto x = bb.find("Fan/x").value();
  std::vector<double> cost;
  for (std::int64_t r = 1; r <= rounds; ++r) {
    std::int64_t t0 = now_ns();
    (void)bb.write(x, r);
    std::int64_t t1 = now_ns();
    cost.push_back(double(t1 - t0) / 1000.0);
    // Paced so every subscriber is back asleep: this measures wake-up, not backlog.
    std::this_thread::sleep_for(std::chrono::microseconds(200 + 50 * k));
  }
  for (pid_t p : kids)
    waitpid(p, nullptr, 0);
  std::vector<double> last(std::size_t(rounds), 0);
  for (int i = 0; i < k; ++i) {
    auto v = bb.view(bb.find("Fan/lat/" + std::to_string(i)).value());
    if (!v)
      continue;
    const double *d = reinterpret_cast<const double *>(v->data().data());
    for (int r = 0; r < rounds; ++r)
      last[std::size_t(r)] = std::max(last[std::size_t(r)], d[r]);
  }
  std::string m = std::to_string(rounds) + " writes paced " + std::to_string(200 + 50 * k) +
                  " us apart to " + std::to_string(k) +
                  " blocked subscriber processes (2 cores); latency = subscriber's clock at wake "
                  "minus the write stamp, max over subscribers per write";
  return {summarize(last, "fanout_" + std::to_string(k), "fb-blocking", "us", m),
          summarize(cost, "fanout_" + std::to_string(k), "fb-blocking-writer", "us",
                    "duration of write() with the futex wake of all subscribers; " + m)};
}

// --- variables: lookup and write cost as the table fills --------------------------------------

std::vector<Stats> fb_vars(const std::string &bin_dir, int n) {
  FbdProc fbd(bin_dir, {"--capacity", std::to_string(n + 16)});
  auto bb = fb::Blackboard::attach(fbd.name, "vars").value();
  std::vector<fb::Handle> hs;
  for (int i = 0; i < n; ++i)
    hs.push_back(bb.declare("V/v" + std::to_string(i), fb::Type::float64).value());
  std::vector<double> look, wr;
  const int reps = std::max(1, 20000 / n);
  for (int rep = 0; rep < std::min(reps * n, 20000); ++rep) {
    int i = rep % n;
    std::string nm = "V/v" + std::to_string(i);
    std::int64_t t0 = now_ns();
    auto h = bb.find(nm);
    std::int64_t t1 = now_ns();
    (void)bb.write(hs[std::size_t(i)], double(rep));
    std::int64_t t2 = now_ns();
    if (!h)
      std::exit(5);
    look.push_back(double(t1 - t0));
    wr.push_back(double(t2 - t1));
  }
  std::string m = std::to_string(n) +
                  " variables declared; each op timed alone with CLOCK_MONOTONIC "
                  "(includes ~20-40 ns of clock read)";
  return {summarize(look, "vars_" + std::to_string(n), "fb-lookup", "ns", "find(name); " + m),
          summarize(wr, "vars_" + std::to_string(n), "fb-write", "ns", "write(handle); " + m)};
}

// --- components: step-period jitter and activation latency -------------------------------------

// Lateness of each periodic wake against its due time: the mechanism every component's step()
// rides on. Measured in a child process pinned to cpu0, optionally with a busy loop on cpu1.
Stats step_jitter(const std::string &bb_name, double hz, int ticks, bool loaded) {
  pid_t hog = -1;
  if (loaded) {
    hog = fork();
    if (hog == 0) {
      pin(1);
      std::atomic<std::uint64_t> x{0};
      for (;;)
        x.fetch_add(1, std::memory_order_relaxed);
    }
  }
  int fds[2];
  if (pipe(fds) != 0)
    std::exit(1);
  pid_t child = fork();
  if (child == 0) {
    pin(0);
    auto bb = fb::Blackboard::attach(bb_name, "jitter").value();
    auto sub = bb.subscribe_periodic({hz, false}).value();
    std::vector<double> late;
    for (int i = 0; i < ticks + 3; ++i) {
      if (!sub.wait(fb::after(5s)).value())
        break;
      double l = double(std::int64_t(bb.now_ns()) - std::int64_t(sub.tick_ns())) / 1000.0;
      if (i >= 3)
        late.push_back(l);
      sub.ack();
    }
    std::size_t n = late.size();
    if (write(fds[1], &n, sizeof n) != sizeof n)
      _exit(1);
    if (n && write(fds[1], late.data(), n * sizeof(double)) != ssize_t(n * sizeof(double)))
      _exit(1);
    _exit(0);
  }
  std::size_t n = 0;
  std::vector<double> late;
  if (read(fds[0], &n, sizeof n) == sizeof n && n < 1000000) {
    late.resize(n);
    std::size_t got = 0;
    while (got < n * sizeof(double)) {
      ssize_t r =
          read(fds[0], reinterpret_cast<char *>(late.data()) + got, n * sizeof(double) - got);
      if (r <= 0)
        break;
      got += std::size_t(r);
    }
  }
  waitpid(child, nullptr, 0);
  close(fds[0]);
  close(fds[1]);
  if (hog > 0) {
    kill(hog, SIGKILL);
    waitpid(hog, nullptr, 0);
  }
  char hzs[16];
  std::snprintf(hzs, sizeof hzs, "%g", hz);
  return summarize(late, std::string("step_jitter_") + hzs + "hz", loaded ? "fb-loaded" : "fb",
                   "us",
                   "lateness of each periodic wake after its due time (blackboard wall clock), " +
                       std::to_string(ticks) + " ticks after 3 warm-up, subscriber on cpu0, " +
                       (loaded ? "a busy loop on cpu1" : "machine otherwise idle"));
}

// Request -> first step: activate() a component process, timed to the stamp of its first step's
// write (both on the blackboard clock).
Stats activation_latency(const std::string &bin_dir, const std::string &bb_name, int rounds) {
  pid_t comp = fork();
  if (comp == 0) {
    std::string exe = bin_dir + "/fb-stub-component";
    int devnull = open("/dev/null", O_WRONLY);
    dup2(devnull, 2);
    execl(exe.c_str(), exe.c_str(), "-b", bb_name.c_str(), "--name", "Lat", "--hz", "100", nullptr);
    _exit(127);
  }
  auto bb = fb::Blackboard::attach(bb_name, "activator").value();
  std::vector<double> lat;
  for (int i = 0; i < 5000; ++i) {
    auto c = fb::component(bb, "Lat");
    if (c && c->state == fb::ComponentState::inactive)
      break;
    std::this_thread::sleep_for(1ms);
  }
  for (int r = 0; r < rounds; ++r) {
    auto h = bb.find("Lat/out/steps");
    std::uint64_t seq = h ? bb.read(*h)->seq : 0;
    std::uint64_t t0 = bb.now_ns();
    if (!fb::activate(bb, "Lat", "bench", true))
      break;
    if (!bb.wait_for_change("Lat/out/steps", seq, fb::after(5s)))
      break;
    auto s = bb.get("Lat/out/steps").value();
    lat.push_back(double(s.stamp_ns - t0) / 1000.0);
    (void)fb::deactivate(bb, "Lat", "bench", true);
    for (int i = 0; i < 5000; ++i) {
      auto c = fb::component(bb, "Lat");
      if (c && c->state == fb::ComponentState::inactive)
        break;
      std::this_thread::sleep_for(100us);
    }
  }
  kill(comp, SIGTERM);
  waitpid(comp, nullptr, 0);
  return summarize(lat, "activation_latency", "fb", "us",
                   "activate() of a component process at 100 Hz to the stamp of its first step's "
                   "write; " +
                       std::to_string(rounds) + " activations, deactivated in between");
}

// --- fb-sim real-time factor: lockstep, as fast as the machine allows ---------------------------

std::vector<Stats> sim_rtf(const std::string &bin_dir, double secs) {
  std::vector<Stats> out;
  for (bool camera : {true, false}) {
    FbdProc fbd(bin_dir, {"--clock", "external"});
    std::string cmd = "'" + bin_dir + "/fb-sim' -b " + fbd.name + " --lockstep --duration " +
                      std::to_string(secs) + (camera ? "" : " --no-camera") + " 2>&1";
    FILE *f = popen(cmd.c_str(), "r");
    char line[512];
    double rtf = 0, wall = 0, sim = 0;
    while (f && std::fgets(line, sizeof line, f))
      if (std::sscanf(line, "fb-sim: %lf s simulated in %lf s (real-time factor %lf", &sim, &wall,
                      &rtf) == 3)
        break;
    if (f)
      pclose(f);
    Stats s;
    s.case_name = "sim_rtf";
    s.system = camera ? "fb-sim-640x480@30" : "fb-sim-physics";
    s.unit = "x";
    s.p50 = s.p90 = s.p99 = s.max = s.mean = rtf;
    s.n = 1;
    s.method = std::to_string(secs) +
               " s of sim time in lockstep (fbd --clock external, no component), " +
               (camera ? "640x480 BGR frames rendered at 30 fps into Camera/image" : "no camera") +
               "; figure = sim time / wall time of the fb-sim process";
    out.push_back(s);
  }
  return out;
}

// --- fb-bridge: two blackboards joined by two mirroring bridges over Cyclone DDS on loopback ----

struct Proc {
  pid_t pid = -1;
  Proc(const std::vector<std::string> &argv) {
    pid = fork();
    if (pid == 0) {
      std::vector<char *> a;
      for (auto &x : argv)
        a.push_back(const_cast<char *>(x.c_str()));
      a.push_back(nullptr);
      int devnull = open("/dev/null", O_WRONLY);
      dup2(devnull, 2);
      execv(a[0], a.data());
      _exit(127);
    }
  }
  ~Proc() {
    kill(pid, SIGTERM);
    waitpid(pid, nullptr, 0);
  }
  double cpu_s() const { // utime + stime from /proc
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
};

std::vector<Stats> bridge_cases(const std::string &bin_dir, int rounds, bool quick) {
  std::vector<Stats> out;
  FbdProc a(bin_dir, {}, "_a"), b(bin_dir, {}, "_b");
  const std::string dom = std::to_string(100 + getpid() % 100);
  Proc ba({bin_dir + "/fb-bridge", "-b", a.name, "--loopback", "--domain", dom, "--mirror", "PP/*",
           "--allow-write", "PP/pong", "--publish", "Camera/*", "--image", "jpeg"});
  Proc bb({bin_dir + "/fb-bridge", "-b", b.name, "--loopback", "--domain", dom, "--mirror", "PP/*",
           "--allow-write", "PP/ping", "--subscribe", "Camera/*", "--allow-write", "Camera/*"});
  auto A = fb::Blackboard::attach(a.name, "bench-ping").value();
  auto ping = A.declare("PP/ping", fb::Type::int64).value(),
       pong = A.declare("PP/pong", fb::Type::int64).value();
  // The echo on B: every PP/ping it sees goes back as PP/pong.
  pid_t echo = fork();
  if (echo == 0) {
    pin(1); // as the raw Cyclone ping-pong: pinger on cpu0, echo on cpu1
    auto B = fb::Blackboard::attach(b.name, "bench-echo").value();
    auto bp = B.declare("PP/ping", fb::Type::int64).value(),
         bq = B.declare("PP/pong", fb::Type::int64).value();
    auto sub = B.subscribe(bp).value();
    for (;;) {
      auto w = sub.wait(fb::after(std::chrono::seconds(5)));
      if (!w || !*w)
        _exit(0);
      (void)B.write(bq, B.read_as<std::int64_t>(bp)->value);
    }
  }
  auto sub = A.subscribe(pong).value();
  pin(0);
  auto round = [&](std::int64_t k, std::chrono::milliseconds limit) {
    (void)A.write(ping, k);
    auto end = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < end) {
      auto w = sub.wait(std::min(end, fb::after(limit)));
      if (!w)
        return false;
      if (A.read_as<std::int64_t>(pong)->value == k)
        return true;
    }
    return false;
  };
  // Discovery and matching: until a round gets through.
  std::int64_t k = 1;
  bool up = false;
  for (int i = 0; i < 300 && !up; ++i)
    up = round(k++, std::chrono::milliseconds(100));
  if (!up) {
    std::fprintf(stderr, "fb-bench: the bridges did not connect\n");
    kill(echo, SIGKILL);
    waitpid(echo, nullptr, 0);
    return out;
  }
  std::vector<double> rtt;
  int lost = 0;
  for (int i = 0; i < rounds + 200; ++i) {
    auto t0 = now_ns();
    bool ok =
        round(k++, std::chrono::milliseconds(200)); // a lost best-effort sample: the next round
    if (!ok) {
      ++lost;
      continue;
    }
    if (i >= 200)
      rtt.push_back(double(now_ns() - t0) / 1000.0);
  }
  out.push_back(summarize(
      rtt, "pingpong_8B", "fb-bridge-x2", "us",
      "round trip A -> bridge -> DDS -> bridge -> B -> bridge -> DDS -> bridge -> A: an int64 "
      "written on blackboard A, echoed by a process on blackboard B; fb-bridge --mirror on "
      "both, Cyclone DDS 0.10 loopback, best-effort stream topic; " +
          std::to_string(lost) + " rounds lost and retried"));
  kill(echo, SIGKILL);
  waitpid(echo, nullptr, 0);
  // Updates per second: A offers writes evenly spaced (a sleep per write, so the writer leaves the
  // 2 cores to the bridges); what B takes in (best-effort keep-last-1 coalesces the rest).
  {
    auto B = fb::Blackboard::attach(b.name, "bench-count").value();
    auto recv_h = B.find("Bridge/received").value();
    for (int per_ms : {1, 5, 20}) {
      auto recv0 = B.read_as<std::int64_t>(recv_h)->value;
      auto t0 = now_ns();
      std::int64_t n = 0;
      const std::int64_t dur = quick ? 300'000'000 : 2'000'000'000;
      const std::int64_t period = 1'000'000 / per_ms;
      while (now_ns() - t0 < dur) {
        (void)A.write(ping, k + n++);
        std::this_thread::sleep_until(
            std::chrono::steady_clock::time_point(std::chrono::nanoseconds(t0 + n * period)));
      }
      double secs = double(now_ns() - t0) / 1e9;
      std::this_thread::sleep_for(std::chrono::milliseconds(200)); // the tail in flight
      auto recv1 = B.read_as<std::int64_t>(recv_h)->value;
      Stats s;
      s.case_name = "bridge_updates_" + std::to_string(per_ms * 1000);
      s.system = "fb-bridge";
      s.unit = "x";
      s.p50 = s.p90 = s.p99 = s.max = s.mean = double(recv1 - recv0) / secs;
      s.n = std::size_t(n);
      s.method = "updates per second taken in on B while A offers " +
                 std::to_string(per_ms * 1000) + " writes/s of one int64, evenly spaced (" +
                 std::to_string(n) +
                 " writes); best-effort keep-last-1: what is not carried is coalesced, the latest "
                 "always arrives";
      out.push_back(s);
    }
  }
  // A 640x480 BGR stream at 30 Hz for 3 s, JPEG: frames that arrive and the bridges' CPU.
  {
    auto img = A.declare("Camera/image", fb::Type::blob).value();
    auto B = fb::Blackboard::attach(b.name, "bench-img").value();
    cv::Mat frame(480, 640, CV_8UC3);
    fb::nao::CameraModel cam = fb::nao::CameraModel::v3();
    fb::sim::render(cam, fb::nao::camera_pose(0, 0, 0, 0, 0.3, false), fb::sim::Field{},
                    Eigen::Vector3d(2, 0.3, 0.0325), fb::sim::Look{}, 1, frame);
    double c0 = ba.cpu_s() + bb.cpu_s();
    const int frames = quick ? 15 : 90;
    auto t0 = now_ns();
    for (int i = 0; i < frames; ++i) {
      auto loan = A.loan(img, 640 * 480 * 3).value();
      std::memcpy(loan.data().data(), frame.data, 640 * 480 * 3);
      loan.header() = {640 * 480 * 3,         640, 480,        640 * 3,
                       fb::PixelFormat::bgr8, 0,   A.now_ns(), std::uint64_t(1000 + i)};
      (void)A.publish(std::move(loan));
      std::this_thread::sleep_until(std::chrono::steady_clock::time_point(
          std::chrono::nanoseconds(t0 + (i + 1) * 33'333'333LL)));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    double wall = double(now_ns() - t0) / 1e9, cpu = ba.cpu_s() + bb.cpu_s() - c0;
    std::uint64_t last = 0;
    if (auto h = B.find("Camera/image"))
      if (auto v = B.view(*h))
        last = v->header().frame;
    Stats s;
    s.case_name = "bridge_image_30hz";
    s.system = "fb-bridge-jpeg";
    s.unit = "x";
    s.p50 = s.p90 = s.p99 = s.max = s.mean = 100 * cpu / wall;
    s.n = std::size_t(frames);
    s.method = "640x480 BGR frames published at 30 Hz on A for " + std::to_string(frames / 30) +
               " s, JPEG q80 across two bridges (default --image-hz 15 caps it); figure = % of one "
               "core used by both "
               "bridge processes together; last frame seen on B: " +
               std::to_string(last) + " of " + std::to_string(1000 + frames - 1);
    out.push_back(s);
  }
  cpu_set_t all;
  CPU_ZERO(&all);
  for (int c = 0; c < int(sysconf(_SC_NPROCESSORS_ONLN)); ++c)
    CPU_SET(c, &all);
  sched_setaffinity(0, sizeof all, &all); // unpinned again for the cases after this one
  return out;
}

// --- a whole FollowBall scenario: fb-sim and the five components, each its own process ---------

Stats followball_rtf(const std::string &bin_dir, int runs) {
  std::string json = "/tmp/fb_bench_eval_" + std::to_string(getpid()) + ".json";
  std::string cmd = "'" + bin_dir + "/fb-eval' --random " + std::to_string(runs) +
                    " --seed 7 --json " + json + " >/dev/null 2>&1";
  double rtf = NAN;
  if (std::system(cmd.c_str()) == 0) {
    std::ifstream in(json);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    auto at = text.find("\"rtf_p50\": ");
    if (at != std::string::npos)
      rtf = std::strtod(text.c_str() + at + 11, nullptr);
  }
  std::remove(json.c_str());
  Stats s;
  s.case_name = "followball_rtf";
  s.system = "fb-eval";
  s.unit = "x";
  s.p50 = s.p90 = s.p99 = s.max = s.mean = rtf;
  s.n = runs;
  s.method =
      "fb-eval --random " + std::to_string(runs) +
      " --seed 7: fbd, fb-sim (640x480@30 BGR) and the five components as processes in lockstep; "
      "figure = p50 over runs of sim time to STOP / wall time from fb-launch's start";
  return s;
}

// --- BallPerception: ms per 640x480 frame (cvtColor to HSV, threshold, largest blob) ----------

std::vector<Stats> ballperception_frame(int frames) {
  cv::setNumThreads(1); // the aim is per core
  fb::nao::CameraModel cam = fb::nao::CameraModel::v3();
  cv::Mat bgr, hsv;
  fb::sim::render(cam, fb::nao::camera_pose(0, 0, 0, 0, 0.3, false), fb::sim::Field{},
                  Eigen::Vector3d(1.5, 0.2, 0.0325), fb::sim::Look{}, 1, bgr);
  fb::BallDetector det;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  std::vector<Stats> out;
  // BGR (the sim's default), HSV (Camera/colorspace = HSV), and the old whole-frame way.
  cv::Mat h2, mask, lab, st, ce; // the reference's scratch, reused like the detector's
  for (int mode : {0, 1, 2}) {
    std::vector<double> ms;
    for (int i = 0; i < frames + 10; ++i) {
      std::int64_t t0 = now_ns();
      fb::BallSeen r;
      if (mode == 0)
        r = det.detect_bgr(bgr, {});
      else if (mode == 1)
        r = det.detect(hsv, {});
      else {
        cv::cvtColor(bgr, h2, cv::COLOR_BGR2HSV);
        cv::inRange(h2, cv::Scalar(5, 120, 70), cv::Scalar(25, 255, 255), mask);
        r.seen = cv::connectedComponentsWithStats(mask, lab, st, ce, 8, CV_32S) > 1;
      }
      std::int64_t t1 = now_ns();
      if (!r.seen)
        std::exit(6);
      if (i >= 10)
        ms.push_back(double(t1 - t0) / 1e6);
    }
    const char *sys = mode == 0 ? "fb-bgr" : mode == 1 ? "fb-hsv" : "opencv-whole-frame";
    const char *how =
        mode == 0   ? "BGR frame: colour table on a half-resolution grid, labels, full-resolution "
                      "box of the largest blob"
        : mode == 1 ? "HSV frame (Camera/colorspace = HSV): thresholds on the grid, labels, box"
                    : "reference: cvtColor to HSV, inRange and connectedComponentsWithStats on the "
                      "whole frame";
    out.push_back(summarize(
        ms, "ballperception_frame", sys, "ms",
        std::string("BallPerception's per-frame work on a rendered 640x480 frame, one core; ") +
            how + "; " + std::to_string(frames) + " frames after 10 warm-up"));
  }
  return out;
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
    if (only.empty())
      return true;
    std::stringstream ss(only);
    std::string item;
    while (std::getline(ss, item, ','))
      if (what.find(item) != std::string::npos)
        return true;
    return false;
  };
  std::vector<Stats> rows;
  auto add = [&](Stats s) {
    std::printf("%-20s %-18s p50 %9.3f  p90 %9.3f  p99 %9.3f  max %10.3f %s  (n=%zu)\n",
                s.case_name.c_str(), s.system.c_str(), s.p50, s.p90, s.p99, s.max, s.unit.c_str(),
                s.n);
    std::fflush(stdout);
    rows.push_back(std::move(s));
  };
  std::printf("machine: %s\n", machine().c_str());
  if (want("limit-spin") || want("pingpong"))
    add(limit_pingpong(false));
  if (want("limit-futex") || want("pingpong"))
    add(limit_pingpong(true));
  {
    FbdProc fbd(bin_dir,
                {"--pool", "4K:64", "--pool", "1M:16", "--pool", "4M:4", "--capacity", "512"});
    if (want("fb-blocking") || want("pingpong"))
      add(fb_pingpong(fbd.name, fb::WaitMode::block));
    if (want("fb-spin") || want("pingpong"))
      add(fb_pingpong(fbd.name, fb::WaitMode::spin));
    if (want("fb-adaptive") || want("pingpong"))
      add(fb_pingpong(fbd.name, fb::WaitMode::adaptive));
    if (want("scalar"))
      for (bool c : {false, true})
        for (auto &s : fb_scalar(fbd.name, c))
          add(s);
    if (want("payload"))
      for (auto b : kPayloads) {
        add(fb_payload(fbd.name, b));
        add(memcpy_payload(b));
      }
    if (want("jitter"))
      for (bool loaded : {false, true})
        for (double hz : {10.0, 100.0, 1000.0})
          add(step_jitter(fbd.name, hz, quick ? int(hz / 5) + 2 : int(hz * 3), loaded));
    if (want("activation"))
      add(activation_latency(bin_dir, fbd.name, quick ? 5 : 50));
    if (want("fanout"))
      for (int k : quick ? std::vector<int>{1, 4} : std::vector<int>{1, 4, 16, 64})
        for (auto &s : fb_fanout(fbd.name, k))
          add(s);
  }
  if (want("ballperception"))
    for (auto &s : ballperception_frame(quick ? 20 : 300))
      add(s);
  if (want("sim") && exists(bin_dir + "/fb-sim"))
    for (auto &s : sim_rtf(bin_dir, quick ? 1.0 : 20.0))
      add(s);
  if (want("followball") && !quick && exists(bin_dir + "/fb-eval"))
    add(followball_rtf(bin_dir, 5));
  if (want("bridge") && exists(bin_dir + "/fb-bridge"))
    for (auto &s : bridge_cases(bin_dir, quick ? 200 : g_rounds / 5, quick))
      add(s);
  if (want("vars"))
    for (int n : quick ? std::vector<int>{100} : std::vector<int>{100, 1000, 10000})
      for (auto &s : fb_vars(bin_dir, n))
        add(s);
  std::string rounds = std::to_string(g_rounds), warm = std::to_string(g_warmup);
  if ((want("iceoryx") || want("pingpong") || want("payload")) &&
      exists(bin_dir + "/fb-bench-iceoryx")) {
    Roudi roudi;
    std::string m = kMethodRtt() + "; iceoryx 2.0.3 untyped pub/sub, loan+publish, take+release, "
                                   "queue 1; RouDi started by fb-bench";
    for (const char *mode : {"waitset", "spin"})
      if (want("iceoryx") || want("pingpong"))
        if (auto r = run_peer({bin_dir + "/fb-bench-iceoryx", mode, rounds, warm, "8"},
                              "pingpong_8B", std::string("iceoryx-") + mode, m + " (" + mode + ")"))
          add(*r);
    if (want("payload") || want("iceoryx"))
      for (auto b : kPayloads)
        if (auto r = run_peer(
                {bin_dir + "/fb-bench-iceoryx", "waitset", rounds, warm, std::to_string(b)},
                "payload_" + std::to_string(b), "iceoryx-loan", m + "; N-byte loan, 8 B written"))
          add(*r);
  }
  if ((want("cyclonedds") || want("pingpong")) && exists(bin_dir + "/fb-bench-cyclonedds"))
    if (auto r = run_peer(
            {bin_dir + "/fb-bench-cyclonedds", rounds, warm, "8"}, "pingpong_8B", "cyclonedds",
            kMethodRtt() + "; Cyclone DDS 0.10 C API on loopback, reliable keep-last-1, "
                           "waitset wake-up"))
      add(*r);
  if (!json_out.empty()) {
    std::ofstream o(json_out);
    o << "{\n  \"machine\": \"" << json_escape(machine())
      << "\",\n  \"quick\": " << (quick ? "true" : "false") << ",\n  \"rows\": [\n";
    for (std::size_t i = 0; i < rows.size(); ++i) {
      auto &r = rows[i];
      const char *u = r.unit.c_str(); // us, ns, or x (a ratio: sim_rtf)
      char buf[1024];
      std::snprintf(
          buf, sizeof buf,
          "    {\"case\": \"%s\", \"system\": \"%s\", \"p50_%s\": %.4f, \"p90_%s\": %.4f, "
          "\"p99_%s\": %.4f, \"max_%s\": %.4f, \"mean_%s\": %.4f, \"n\": %zu, "
          "\"method\": \"%s\"}%s\n",
          r.case_name.c_str(), r.system.c_str(), u, r.p50, u, r.p90, u, r.p99, u, r.max, u, r.mean,
          r.n, json_escape(r.method).c_str(), i + 1 < rows.size() ? "," : "");
      o << buf;
    }
    o << "  ]\n}\n";
  }
  return 0;
}
