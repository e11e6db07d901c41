// fb-bench-iceoryx: iceoryx 2.0.3 (Debian) on the same ping-pong and payload sweep as fb-bench,
// so the two are compared in one run. Needs a running iox-roudi (fb-bench starts and stops it).
//   fb-bench-iceoryx waitset|spin ROUNDS WARMUP PAYLOAD_BYTES
// Prints one line: p50 p90 p99 max mean n (microseconds).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sched.h>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

#include "iceoryx_posh/popo/untyped_publisher.hpp"
#include "iceoryx_posh/popo/untyped_subscriber.hpp"
#include "iceoryx_posh/popo/wait_set.hpp"
#include "iceoryx_posh/runtime/posh_runtime.hpp"

#include "../pingpong.hpp"

using fbbench::now_ns;
using fbbench::pin;

namespace {

// Waits for one sample and returns its first 8 bytes (the round number).
std::uint64_t receive(iox::popo::UntypedSubscriber &sub, iox::popo::WaitSet<> *ws) {
  for (;;) {
    auto r = sub.take();
    if (!r.has_error()) {
      std::uint64_t v;
      std::memcpy(&v, r.value(), 8);
      sub.release(r.value());
      return v;
    }
    if (ws)
      ws->wait();
  }
}

void send(iox::popo::UntypedPublisher &pub, std::uint64_t k, std::uint32_t bytes) {
  for (;;) {
    auto l = pub.loan(bytes);
    if (l.has_error())
      continue;
    void *p = l.value();
    std::memcpy(p, &k, 8); // written in place: no payload copy besides the 8-byte header
    pub.publish(p);
    return;
  }
}

int run(bool waitset, bool is_ping, int rounds, int warmup, std::uint32_t bytes, int ready_fd,
        std::vector<double> *rtt) {
  std::string name = is_ping ? "fbbench-ping" : "fbbench-pong";
  iox::runtime::PoshRuntime::initRuntime(
      iox::RuntimeName_t(iox::cxx::TruncateToCapacity, name.c_str()));
  iox::popo::PublisherOptions po;
  po.historyCapacity = 0;
  iox::popo::SubscriberOptions so;
  so.queueCapacity = 1;
  iox::popo::UntypedPublisher pub({"fbbench", is_ping ? "ping" : "pong", "x"}, po);
  iox::popo::UntypedSubscriber sub({"fbbench", is_ping ? "pong" : "ping", "x"}, so);
  std::unique_ptr<iox::popo::WaitSet<>> ws;
  if (waitset) {
    ws = std::make_unique<iox::popo::WaitSet<>>();
    ws->attachState(sub, iox::popo::SubscriberState::HAS_DATA).or_else([](auto) { std::exit(3); });
  }
  // Both sides wait until they see each other before the first round.
  while (!pub.hasSubscribers())
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  if (ready_fd >= 0) {
    char c = 1;
    if (write(ready_fd, &c, 1) != 1)
      return 1;
  }
  const std::uint64_t total = std::uint64_t(rounds) + std::uint64_t(warmup);
  for (std::uint64_t k = 1; k <= total; ++k) {
    if (is_ping) {
      std::int64_t t0 = now_ns();
      send(pub, k, bytes);
      while (receive(sub, ws.get()) != k) {
      }
      std::int64_t t1 = now_ns();
      if (k > std::uint64_t(warmup))
        rtt->push_back(double(t1 - t0) / 1000.0);
    } else {
      while (receive(sub, ws.get()) != k) {
      }
      send(pub, k, bytes);
    }
  }
  return 0;
}

} // namespace

int main(int argc, char **argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: fb-bench-iceoryx waitset|spin ROUNDS WARMUP PAYLOAD_BYTES\n");
    return 1;
  }
  bool waitset = std::string(argv[1]) == "waitset";
  int rounds = std::atoi(argv[2]), warmup = std::atoi(argv[3]);
  std::uint32_t bytes = std::uint32_t(std::max(8, std::atoi(argv[4])));
  int fds[2];
  if (pipe(fds) != 0)
    return 1;
  pid_t echo = fork();
  if (echo == 0) {
    pin(1);
    std::exit(run(waitset, false, rounds, warmup, bytes, fds[1],
                  nullptr)); // runs the runtime's destructor: RouDi sees a clean exit
  }
  pin(0);
  std::vector<double> rtt;
  rtt.reserve(std::size_t(rounds));
  int rc = run(waitset, true, rounds, warmup, bytes, -1, &rtt);
  int st = 0;
  waitpid(echo, &st, 0);
  if (rc || rtt.empty())
    return 2;
  auto q = fbbench::summarize(rtt, "", "", "us", ""); // the same percentiles as fb-bench's
  std::printf("%.4f %.4f %.4f %.4f %.4f %zu\n", q.p50, q.p90, q.p99, q.max, q.mean, q.n);
  return 0;
}
