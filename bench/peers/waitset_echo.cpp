// The echo side of fb-bench's kernel cases: a WaitSet on Ping/x (and four idle variables, as a
// bridge follows many), answering each k with Pong/x = k. Its own process, so it probes the
// kernel itself: FB_KERNEL_FALLBACK in its environment decides which WaitSet path it takes.
//   fb-bench-waitset-echo BLACKBOARD ROUNDS
#include <cstdio>
#include <cstdlib>
#include <string>

#include <fb/blackboard.hpp>
#include <fb/waitset.hpp>

// NOLINTNEXTLINE(bugprone-exception-escape): only a bug throws here; terminate reports it.
int main(int argc, char **argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: fb-bench-waitset-echo BLACKBOARD ROUNDS\n");
    return 1;
  }
  auto bb = fb::Blackboard::attach(argv[1], "waitset-echo");
  if (!bb)
    return 4;
  long total = std::strtol(argv[2], nullptr, 10);
  auto ping = bb->find("Ping/x"), pong = bb->find("Pong/x"), ready = bb->find("Echo/ready");
  if (!ping || !pong || !ready)
    return 2;
  fb::WaitSet ws(*bb);
  (void)ws.attach(*ping);
  for (int i = 0; i < 4; ++i)
    if (auto h = bb->declare("Idle/v" + std::to_string(i), fb::Type::int64))
      (void)ws.attach(*h);
  (void)bb->write(*ready, std::int64_t{1});
  for (long k = 1; k <= total; ++k) {
    for (;;) {
      auto v = bb->read_as<std::int64_t>(*ping);
      if (!v)
        return 4;
      if (v->value == k)
        break;
      if (!ws.wait(fb::kForever))
        return 4;
    }
    (void)bb->write(*pong, std::int64_t(k));
  }
  return 0;
}
