// Counter: a component of your own. While active it adds `step` to Counter/count at its
// frequency (not while Counter/hold is true), and starts again from 0 at each activation.
#include "fb/component.hpp"

class Counter : public fb::Component {
public:
  static fb::Contract contract() {
    return {.name = "Counter", .doc = "counts while active", .freq_hz = 20};
  }
  fb::Status on_activate() override {
    count_ = 0;
    return {};
  }
  void step() override {
    if (hold_.value_or(false)) // never written: not holding (read() gives value, age, seq)
      return;
    count_ += step_;
    out_.write(count_); // a failed write is counted in Counter/stats/write_errors
  }

private:
  // Each port and parameter declared once, here: its name, doc, range, default (a default
  // outside its range does not compile). "./" names are the instance's: `fb-counter --name C2`
  // reads C2/hold, writes C2/count.
  fb::Input<bool> hold_{this, "./hold", "while true, the count stays"};
  fb::Output<std::int64_t> out_{this, "./count", "steps so far, times step"};
  fb::Param<std::int64_t> step_{this, "step", {1, 1, 100}, "added each step"};
  std::int64_t count_ = 0;
};

int main(int argc, char **argv) {
  return fb::run_component<Counter>(argc, argv);
}
