// docs/blackboard.md's API example (tests/readme_test.cpp checks they stay identical).
#include <cstdio>
#include <fb/blackboard.hpp>

int main(int argc, char **argv) {
  using namespace std::chrono_literals;
  // Attach to the blackboard fbd owns ($FB_BLACKBOARD or "default"), under a process name.
  auto att = fb::Blackboard::attach(argc > 1 ? argv[1] : "", "hello");
  if (!att) { // errors are values, never throws: "no blackboard 'default': is fbd running?"
    std::fprintf(stderr, "fb-hello: %s\n", att.message().c_str());
    return 4;
  }
  fb::Blackboard bb = std::move(*att);

  // Declare once, then read and write by handle: O(1), no lookup, never blocks.
  fb::Handle x = bb.declare("BallPerception/x", fb::Type::float64).value();
  fb::Handle pan = bb.declare("Head/pan", fb::Type::float64).value();

  // The paper's direct connection: reads of Head/pan now return 0.5 * BallPerception/x.
  if (auto st = bb.connect("BallPerception/x", "Head/pan", 0.5); !st) {
    std::fprintf(stderr, "%s\n", st.message().c_str());
    return 1;
  }
  auto sub = bb.subscribe(pan, {fb::Trigger::on_write, /*max_hz=*/10}).value();

  if (auto st = bb.write(x, 0.8); !st)
    return 1;                                             // value() of an error would abort
  if (sub.wait(fb::after(1s)).value()) {                  // woken across processes by futex
    fb::Read<double> r = bb.read_as<double>(pan).value(); // 0.4, with the write's seq
    std::printf("Head/pan = %.2f (seq %llu)\n", r.value, (unsigned long long)r.seq);
  }
  return 0;
}
