// Limits (a shared cache line, spinning or futex) and the blackboard itself: ping-pong, scalar
// writes, payload sweep, fan-out, many variables.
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

namespace {

void futex_wait(std::atomic<std::uint32_t> *w, std::uint32_t v) {
  syscall(SYS_futex, reinterpret_cast<std::uint32_t *>(w), FUTEX_WAIT, v, nullptr, nullptr, 0);
}
void futex_wake(std::atomic<std::uint32_t> *w) {
  syscall(SYS_futex, reinterpret_cast<std::uint32_t *>(w), FUTEX_WAKE, 1, nullptr, nullptr, 0);
}

// --- limits: a shared cache line, spinning or futex ------------------------------------------

struct alignas(64) Line {
  std::atomic<std::uint32_t> ping{0};
  char pad[60];
  std::atomic<std::uint32_t> pong{0};
};

} // namespace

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
  return summarize(rtt, "pingpong_8B", futex ? "limit-futex" : "limit-spin", "us", method_rtt());
}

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
                   method_rtt() + "; write Ping/x, subscription wake, read, write Pong/x");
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

// --- payload sweep: publish N bytes, the echo answers with an 8-byte scalar --------------------

extern const std::vector<std::size_t> kPayloads;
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
                   method_rtt() + "; loan, write 8 B in place, publish; echo views it in place and "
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
                   method_rtt() + "; memcpy in and out of shared memory, raw futex wake-ups");
}

// --- fan-out: one writer, k blocked subscriber processes -------------------------------------

std::vector<Stats> fb_fanout(const std::string &bb_name, int k, bool fifo) {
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
  // With the writer at SCHED_FIFO (a launch file's `priority`), the woken subscribers cannot
  // preempt it on its way out of the wake: its write() is then the syscall's own cost.
  sched_param rt{.sched_priority = 1};
  bool refused = fifo && sched_setscheduler(0, SCHED_FIFO, &rt) != 0;
  if (refused) // still run, so the subscribers end; report nothing
    std::fprintf(stderr,
                 "fb-bench: fanout_%d fb-blocking-writer-fifo skipped: SCHED_FIFO is "
                 "not permitted here\n",
                 k);
  std::vector<double> cost;
  for (std::int64_t r = 1; r <= rounds; ++r) {
    std::int64_t t0 = now_ns();
    (void)bb.write(x, r);
    std::int64_t t1 = now_ns();
    cost.push_back(double(t1 - t0) / 1000.0);
    // Paced so every subscriber is back asleep: this measures wake-up, not backlog.
    std::this_thread::sleep_for(std::chrono::microseconds(200 + 50 * k));
  }
  if (fifo && !refused) {
    sched_param other{.sched_priority = 0};
    (void)sched_setscheduler(0, SCHED_OTHER, &other);
  }
  for (pid_t p : kids)
    waitpid(p, nullptr, 0);
  if (refused)
    return {};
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
  const std::string tag = fifo ? "-fifo" : "", who = fifo ? "; the writer at SCHED_FIFO 1" : "";
  return {summarize(last, "fanout_" + std::to_string(k), "fb-blocking" + tag, "us", m + who),
          summarize(cost, "fanout_" + std::to_string(k), "fb-blocking-writer" + tag, "us",
                    "duration of write() with the futex wake of all subscribers; " + m + who)};
}

// The same fan-out with nothing but a futex: k processes FUTEX_WAIT on one shared word, the
// writer bumps it and wakes all with one FUTEX_WAKE; the latency is the waker's clock at its
// stamp minus the writer's, max over the k per write. What any one-word design can reach here.
std::vector<Stats> limit_fanout(int k) {
  const int rounds = std::max(200, g_rounds / 20);
  const std::size_t bytes = 4096 + std::size_t(k) * std::size_t(rounds) * sizeof(double);
  void *m = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  auto *word = new (m) std::atomic<std::uint32_t>{0};
  auto *stamp = new (static_cast<char *>(m) + 64) std::atomic<std::int64_t>{0};
  auto *ready = new (static_cast<char *>(m) + 128) std::atomic<int>{0};
  auto *lat = reinterpret_cast<double *>(static_cast<char *>(m) + 4096);
  std::vector<pid_t> kids;
  for (int i = 0; i < k; ++i) {
    pid_t p = fork();
    if (p == 0) {
      ready->fetch_add(1);
      for (std::uint32_t r = 1; r <= std::uint32_t(rounds);) {
        std::uint32_t w = word->load(std::memory_order_acquire);
        if (w < r) {
          syscall(SYS_futex, reinterpret_cast<std::uint32_t *>(word), FUTEX_WAIT, w, nullptr,
                  nullptr, 0);
          continue;
        }
        lat[std::size_t(i) * std::size_t(rounds) + (w - 1)] =
            double(now_ns() - stamp->load(std::memory_order_acquire)) / 1000.0;
        r = w + 1;
      }
      _exit(0);
    }
    kids.push_back(p);
  }
  while (ready->load() < k)
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  std::this_thread::sleep_for(std::chrono::milliseconds(20)); // all of them in FUTEX_WAIT
  std::vector<double> cost, last(std::size_t(rounds), 0);
  for (std::uint32_t r = 1; r <= std::uint32_t(rounds); ++r) {
    std::int64_t t0 = now_ns();
    stamp->store(t0, std::memory_order_release);
    word->store(r, std::memory_order_release);
    syscall(SYS_futex, reinterpret_cast<std::uint32_t *>(word), FUTEX_WAKE, INT32_MAX, nullptr,
            nullptr, 0);
    cost.push_back(double(now_ns() - t0) / 1000.0);
    std::this_thread::sleep_for(std::chrono::microseconds(200 + 50 * k)); // as fb_fanout's
  }
  for (pid_t p : kids)
    waitpid(p, nullptr, 0);
  for (int i = 0; i < k; ++i)
    for (int r = 0; r < rounds; ++r)
      last[std::size_t(r)] = std::max(last[std::size_t(r)],
                                      lat[std::size_t(i) * std::size_t(rounds) + std::size_t(r)]);
  munmap(m, bytes);
  std::string mth = std::to_string(rounds) + " wakes paced as fb-blocking's to " +
                    std::to_string(k) + " processes in FUTEX_WAIT on one shared word (2 cores)";
  return {summarize(last, "fanout_" + std::to_string(k), "limit-futex", "us",
                    "latency to the last waker; " + mth),
          summarize(cost, "fanout_" + std::to_string(k), "limit-futex-writer", "us",
                    "duration of the one FUTEX_WAKE(all); " + mth)};
}

// --- variables: lookup and write cost as the table fills --------------------------------------

namespace {

// Resident memory of a process, MB (VmRSS: its private pages and the shared ones it touched).
double rss_mb(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(f, line);)
    if (line.rfind("VmRSS:", 0) == 0)
      return std::stod(line.substr(6)) / 1024.0;
  return 0;
}

Stats one_figure(const std::string &c, const std::string &sys, double v, const std::string &m) {
  Stats s;
  s.case_name = c, s.system = sys, s.unit = "MB", s.method = m, s.n = 1;
  s.p50 = s.p90 = s.p99 = s.max = s.mean = v;
  return s;
}

// The segment's size, fbd's resident memory and a registered component's (fb-stub-component,
// inactive) with n variables declared and written once.
std::vector<Stats> memory_rows(const std::string &bin_dir, const FbdProc &fbd, int n) {
  auto bb = fb::Blackboard::attach(fbd.name, "memory").value();
  Proc comp({bin_dir + "/fb-stub-component", "-b", fbd.name, "--name", "Mem", "--hz", "10"});
  for (int i = 0; i < 5000; ++i) { // polls its start-up: nothing to wait on before it registers
    auto c = fb::component(bb, "Mem");
    if (c && c->state == fb::ComponentState::inactive)
      break;
    std::this_thread::sleep_for(1ms);
  }
  std::string c = "memory_" + std::to_string(n) + "_vars";
  std::string m = std::to_string(n) + " float64 variables declared and written, fbd --capacity " +
                  std::to_string(n + 64) + ", default pools";
  return {one_figure(c, "segment", double(bb.daemon_info().segment_bytes) / (1 << 20),
                     "the segment's bytes (/dev/shm/fb.NAME, reserved whole at start); " + m),
          one_figure(c, "fbd-rss", rss_mb(fbd.pid), "fbd's VmRSS; " + m),
          one_figure(c, "component-rss", rss_mb(comp.pid),
                     "a registered component's VmRSS (fb-stub-component, inactive); " + m)};
}

} // namespace

std::vector<Stats> fb_vars(const std::string &bin_dir, int n) {
  FbdProc fbd(bin_dir, {"--capacity", std::to_string(n + 64)});
  auto bb = fb::Blackboard::attach(fbd.name, "vars").value();
  std::vector<fb::Handle> hs;
  hs.reserve(std::size_t(n));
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
  std::vector<Stats> out{
      summarize(look, "vars_" + std::to_string(n), "fb-lookup", "ns", "find(name); " + m),
      summarize(wr, "vars_" + std::to_string(n), "fb-write", "ns", "write(handle); " + m)};
  for (auto &s : memory_rows(bin_dir, fbd, n))
    out.push_back(s);
  return out;
}

} // namespace fbbench
