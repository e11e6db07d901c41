// fb::Component: a behaviour component as its own process (the paper's §IV). Its whole contract
// sits in one static function, the way B-Human's MODULE block does, and its typed ports and
// parameters are members bound to that contract by name when it registers:
//
//   class Head : public fb::Component {
//   public:
//     static fb::Contract contract() {
//       return {.name = "Head", .freq_hz = 10, .actuators = {"head"},
//               .inputs = {{"./pan", fb::Type::float64, "pan error", -1, 1}},
//               .outputs = {{"HeadYaw/velocity", fb::Type::float64, "rad/s", -8.27, 8.27}},
//               .params = {{"kp", fb::Type::float64, 2.0, 0, 20, "proportional gain"}}};
//     }
//     void step() override { yaw_.write(kp_ * pan_.value_or(0.0, 0.5)); }
//   private:
//     fb::Input<double> pan_{this, "./pan"};
//     fb::Output<double> yaw_{this, "HeadYaw/velocity"};
//     fb::Param<double> kp_{this, "kp"};
//   };
//   int main(int argc, char **argv) { return fb::run_component<Head>(argc, argv); }
//
// "./x" is Name/x under the instance's name (--name Head2: Head2/pan), any other name is
// absolute. A member whose name or C++ type disagrees with the contract stops the process before
// it registers, with one line naming it (exit 1): no silent 0 for a misspelt gain.
//
// The process attaches, registers (contract published as Name/contract, JSON), and waits
// inactive. While active, step() runs at Name/freq Hz on the blackboard clock (lockstep when the
// clock is external, in ascending `order` within a tick). Parameters are Name/param/P.
//
// Errors are values: on_activate() returns a Status (an error refuses the activation with its
// message: fbctl activate exits 3); a step() that throws is caught, logged with the component's
// name, and the component goes to state `error` with its actuators at their safe values, the
// process alive; an Output's failed write is counted in Name/stats/write_errors (fbctl ps WERR).
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "fb/activation.hpp"
#include "fb/blackboard.hpp"

namespace fb {

struct Port {
  std::string name; // blackboard variable; "./x" = Name/x under this component's name
  Type type = Type::float64;
  std::string doc;
  double min = 0, max = 0; // meaning range; 0,0: none
  // An input read as the previous tick left it (B-Human's USES): feedback that must not order
  // the reader after its writer, e.g. a parent reading the status of a child it commands.
  bool feedback = false;
};

struct Contract {
  std::string name;
  std::string doc;
  double freq_hz = 10;
  // Step order within one lockstep tick: at least this, and after every writer of what it reads
  // (derived at activation, fb/step_order.hpp). 0 unless it must come later (a referee: 9).
  int order = 0;
  std::vector<ActuatorSpec> actuators; // "legs", or a spec with its commands (fb/nao/actuators.hpp)
  std::vector<Port> inputs, outputs;
  std::vector<ParamSpec> params;
  std::vector<std::string> children; // components it may activate
};

std::string contract_json(const Contract &c);

class Component;
class Runtime;

// One read of an input: its value, how old it is on the blackboard clock, and its write count.
template <class T> struct In {
  T value{};
  double age_s = 0;
  std::uint64_t seq = 0;
};

inline constexpr double kAnyAge = std::numeric_limits<double>::infinity();

namespace detail {
template <class T> constexpr Type port_type() {
  if constexpr (std::is_same_v<T, bool>)
    return Type::boolean;
  else if constexpr (std::is_same_v<T, std::int64_t>)
    return Type::int64;
  else if constexpr (std::is_same_v<T, double>)
    return Type::float64;
  else if constexpr (std::is_same_v<T, std::string>)
    return Type::string;
  else if constexpr (std::is_same_v<T, std::vector<double>>)
    return Type::vector;
  else if constexpr (std::is_same_v<T, BlobRef>) // read its bytes with bb().view(handle())
    return Type::blob;
  else
    static_assert(!sizeof(T), "a port is bool, std::int64_t, double, std::string, "
                              "std::vector<double> or fb::BlobRef");
}

// What Input, Output and Param share: the member registers itself with its component when
// constructed; the runtime binds it (checks it against the contract, finds its handle).
class Binding {
public:
  enum Kind { input, output, param };
  Binding(Component *c, Kind k, std::string name, Type t);
  Binding(const Binding &) = delete;
  Binding &operator=(const Binding &) = delete;
  Kind kind() const { return kind_; }
  Type type() const { return type_; }
  const std::string &declared() const { return name_; } // as the member was given it
  Handle handle() const { return h_; }

protected:
  Component *c_;
  Handle h_;
  // Never written (seq 0): not_found; older than max_age_s: timeout. Sets age_s either way.
  Status check_age(std::uint64_t seq, std::uint64_t stamp_ns, double max_age_s,
                   double &age_s) const;
  void count_write(const Status &st) const;

private:
  friend class ::fb::Component;
  friend class ::fb::Runtime;
  Kind kind_;
  std::string name_;
  Type type_;
};
} // namespace detail

// An input port: Input<double> pan{this, "./pan"}.
template <class T> class Input : public detail::Binding {
public:
  Input(Component *c, std::string name)
      : Binding(c, input, std::move(name), detail::port_type<T>()) {}
  // Error: never written (not_found), older than max_age_s (timeout), or the blackboard's.
  Result<In<T>> read(double max_age_s = kAnyAge) const;
  // The value, or fallback when it is missing or older than max_age_s.
  T value_or(T fallback, double max_age_s = kAnyAge) const {
    auto r = read(max_age_s);
    return r ? std::move(r.value().value) : std::move(fallback);
  }
};

// An output port. write() counts a failure in Name/stats/write_errors; try_write() returns it.
template <class T> class Output : public detail::Binding {
public:
  Output(Component *c, std::string name)
      : Binding(c, output, std::move(name), detail::port_type<T>()) {}
  void write(const T &v) const { count_write(try_write(v)); }
  Status try_write(const T &v) const;
};

// A parameter (Name/param/P): its current value, range-checked by activate/modulate.
template <class T> class Param : public detail::Binding {
  static_assert(std::is_same_v<T, bool> || std::is_same_v<T, std::int64_t> ||
                    std::is_same_v<T, double>,
                "a parameter is bool, std::int64_t or double");

public:
  Param(Component *c, std::string name)
      : Binding(c, param, std::move(name), detail::port_type<T>()) {}
  T get() const;
  operator T() const { return get(); }
};

class Component {
public:
  virtual ~Component() = default;
  // An error refuses the activation with its message (the component stays inactive).
  virtual Status on_activate() { return {}; }
  virtual void step() = 0;
  virtual void on_deactivate() {}

  Blackboard &bb() { return *bb_; }
  const Contract &contract() const { return contract_; }
  const std::string &name() const { return contract_.name; }
  // By name, for components that choose their ports at run time. A name that is not in the
  // contract is Errc::not_found, its message naming it and where to look.
  Result<double> param(std::string_view p) const;
  Result<Handle> port(std::string_view var) const; // "./x" or the full name
  double now_s() const { return double(bb_->now_ns()) / 1e9; }
  std::uint64_t steps() const { return steps_; }

  // A parent's verbs, held in this component's name.
  Status activate(std::string_view child, const Settings &s = {});
  Status deactivate(std::string_view child);
  Status modulate(std::string_view child, const Settings &s);
  Status connect(std::string_view src, std::string_view dst, double gain = 1, double offset = 0);

private:
  friend class Runtime;
  friend class detail::Binding;
  Blackboard *bb_ = nullptr;
  Contract contract_;
  std::vector<std::pair<std::string, Handle>> ports_, params_;
  std::vector<detail::Binding *> bindings_;
  std::uint64_t steps_ = 0, write_errors_ = 0;
};

// --- the typed members' bodies -----------------------------------------------------------------
template <class T> Result<In<T>> Input<T>::read(double max_age_s) const {
  In<T> in;
  std::uint64_t stamp = 0;
  if constexpr (std::is_arithmetic_v<T>) { // the allocation-free typed read; links convert
    auto r = c_->bb().template read_as<T>(h_);
    if (!r)
      return r.error();
    in.value = r->value, in.seq = r->seq, stamp = r->stamp_ns;
  } else {
    auto r = c_->bb().read(h_);
    if (!r)
      return r.error();
    in.seq = r->seq, stamp = r->stamp_ns;
    if (auto *v = std::get_if<T>(&r->value))
      in.value = std::move(*v);
  }
  if (auto st = check_age(in.seq, stamp, max_age_s, in.age_s); !st)
    return st.error();
  return in;
}

template <class T> Status Output<T>::try_write(const T &v) const {
  return c_->bb().write(h_, v);
}

template <class T> T Param<T>::get() const {
  auto r = c_->bb().read_as<T>(h_);
  return r ? r->value : T{};
}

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
