// Counter: a component of your own. While active it adds `step` to Counter/count at its
// frequency, and it starts again from 0 at each activation.
#include "fb/component.hpp"

class Counter : public fb::Component {
public:
  static fb::Contract contract() {
    return {.name = "Counter",
            .doc = "counts while active",
            .freq_hz = 20,
            .outputs = {{"./count", fb::Type::int64, "steps so far, times step"}},
            .params = {{"step", fb::Type::int64, 1, 1, 100, "added each step"}}};
  }
  void on_activate() override {
    count_ = 0;
    out_ = port(name() + "/count");
  }
  void step() override {
    count_ += std::int64_t(param("step"));
    (void)bb().write(out_, count_);
  }

private:
  fb::Handle out_;
  std::int64_t count_ = 0;
};

int main(int argc, char **argv) {
  return fb::run_component<Counter>(argc, argv);
}
