// fb::Component: a behaviour component as its own process (the paper's §IV). Its whole contract
// sits in one static function, the way B-Human's MODULE block does:
//
//   class Head : public fb::Component {
//   public:
//     static fb::Contract contract() {
//       return {.name = "Head", .freq_hz = 10, .order = 1, .actuators = {"head"},
//               .inputs = {{"Head/pan", fb::Type::float64, "pan error", -1, 1}},
//               .outputs = {{"HeadYaw/velocity", fb::Type::float64, "rad/s", -8.27, 8.27}},
//               .params = {{"kp", fb::Type::float64, 2.0, 0, 20, "proportional gain"}}};
//     }
//     void step() override { ... }
//   };
//   int main(int argc, char **argv) { return fb::run_component<Head>(argc, argv); }
//
// The process attaches, registers (contract published as Name/contract, JSON), and waits
// inactive. While active, step() runs at Name/freq Hz on the blackboard clock (lockstep when the
// clock is external, in ascending `order` within a tick). Parameters are Name/param/P.
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "fb/activation.hpp"
#include "fb/blackboard.hpp"

namespace fb {

struct Port {
  std::string name; // blackboard variable; "./x" = Name/x under this component's name
  Type type = Type::float64;
  std::string doc;
  double min = 0, max = 0; // meaning range; 0,0: none
};

struct Contract {
  std::string name;
  std::string doc;
  double freq_hz = 10;
  int order = 0; // step order within one lockstep tick: perception < control < decision
  std::vector<ActuatorSpec> actuators; // "legs", or a spec with its commands (fb/nao/actuators.hpp)
  std::vector<Port> inputs, outputs;
  std::vector<ParamSpec> params;
  std::vector<std::string> children; // components it may activate
};

std::string contract_json(const Contract &c);

class Component {
public:
  virtual ~Component() = default;
  virtual void on_activate() {}
  virtual void step() = 0;
  virtual void on_deactivate() {}

  Blackboard &bb() { return *bb_; }
  const Contract &contract() const { return contract_; }
  const std::string &name() const { return contract_.name; }
  // The current value of a parameter (Name/param/P), read by handle.
  double param(std::string_view p) const;
  // Handles of the contract's ports, by variable name (declared at start).
  Handle port(std::string_view var) const;
  double now_s() const { return double(bb_->now_ns()) / 1e9; }
  std::uint64_t steps() const { return steps_; }

  // A parent's verbs, held in this component's name.
  Status activate(std::string_view child, const Settings &s = {});
  Status deactivate(std::string_view child);
  Status modulate(std::string_view child, const Settings &s);
  Status connect(std::string_view src, std::string_view dst, double gain = 1, double offset = 0);

private:
  friend class Runtime;
  Blackboard *bb_ = nullptr;
  Contract contract_;
  std::vector<std::pair<std::string, Handle>> ports_, params_;
  std::uint64_t steps_ = 0;
};

struct RunOptions {
  std::string blackboard;  // "" = $FB_BLACKBOARD or default
  std::string name;        // "" = the contract's
  bool reattach = false;   // when fbd goes away, wait for a new one, register afresh (inactive)
  double heartbeat_ms = 0; // while active; 0 = 3 periods + 100 ms
};

// Parses --blackboard/-b NAME, --name NAME, --reattach, --heartbeat-ms MS, --contract, --help;
// runs until SIGTERM/SIGINT, or until fbd goes away. Exit: 0 clean, 1 bad contract or options,
// 3 name already running or a variable it needs cannot be declared, 4 no blackboard or fbd gone
// (one line: `PROG: blackboard 'X' is gone: fbd (pid N) died`).
int run_component(int argc, char **argv, Contract contract, std::unique_ptr<Component> c);
// The same, options already parsed (a component with command-line options of its own).
int run_component(const RunOptions &o, Contract contract, std::unique_ptr<Component> c);
template <class T> int run_component(int argc, char **argv) {
  return run_component(argc, argv, T::contract(), std::make_unique<T>());
}

} // namespace fb
