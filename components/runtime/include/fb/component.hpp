// fb::Component: a behaviour component as its own process (the paper's §IV). Each port and
// parameter is declared once, by the typed member that reads or writes it (its name, doc, range,
// default); the runtime assembles the contract from the members (B-Human's MODULE block, with the
// declaration and the member one line). What belongs to the component as a whole (name, rate,
// actuators, children) is in its static contract():
//
//   class Head : public fb::Component {
//   public:
//     static fb::Contract contract() {
//       return {.name = "Head", .freq_hz = 10, .actuators = {"head"}};
//     }
//     void step() override { yaw_.write(kp_ * pan_.value_or(0.0, 0.5)); }
//   private:
//     fb::Input<double> pan_{this, "./pan", "pan error", {-1, 1}};
//     fb::Output<double> yaw_{this, "HeadYaw/velocity", "rad/s", {-8.27, 8.27}};
//     fb::Param<double> kp_{this, "kp", {2.0, 0, 20}, "proportional gain"};
//   };
//   int main(int argc, char **argv) { return fb::run_component<Head>(argc, argv); }
//
// Adding a gain is one line. A name with a bad character or an empty part, or a default outside
// its range, does not compile (GCC); what only run time knows (a name chosen at run time, a name
// too long with the instance's prefix, a name declared twice) stops the process before it
// registers, with one line naming it (exit 1). "./x" is Name/x under the instance's name
// (--name Head2: Head2/pan), any other name is absolute. A member given only a name refers to a
// port the static contract lists (for components that choose their ports at run time).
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
#include <string_view>
#include <tuple>
#include <type_traits>
#include <vector>

#include "fb/activation.hpp"
#include "fb/blackboard.hpp"
#include "fb/typed_record.hpp"

namespace fb {

struct Port {
  std::string name; // blackboard variable; "./x" = Name/x under this component's name
  Type type = Type::float64;
  std::string doc;
  double min = 0, max = 0; // meaning range; 0,0: none
  // An input read as the previous tick left it (B-Human's USES): feedback that must not order
  // the reader after its writer, e.g. a parent reading the status of a child it commands.
  bool feedback = false;
  std::vector<std::string> fields; // a record's (FB_RECORD), in the order it is stored
};

struct Contract {
  std::string name;
  std::string doc;
  double freq_hz = 10;
  // Step order within one lockstep tick: at least this, and after every writer of what it reads
  // (derived at activation, fb/step_order.hpp). 0 unless it must come later (a referee: 9).
  int order = 0;
  std::vector<ActuatorSpec> actuators; // "legs", or a spec with its commands (fb/nao/actuators.hpp)
  // Usually empty: the typed members declare the ports and parameters, and the runtime adds
  // them here. Listed: ports a component chooses at run time (Component::port()), or Python's.
  std::vector<Port> inputs, outputs;
  std::vector<ParamSpec> params;
  std::vector<std::string> children; // components it may activate
};

// --- what a typed member declares --------------------------------------------------------------
namespace detail {
// Called only when a check below fails at compile time: its name is the compiler's message.
void a_name_is_1_to_63_chars_of_letters_digits_underscore_dot_dash_in_parts_joined_by_slash();
void a_default_lies_within_its_range_and_min_is_not_above_max();
} // namespace detail

// A typed member's variable name, checked where it is written.
class Name {
public:
  template <std::size_t N> consteval Name(const char (&s)[N]) : Name(std::string_view(s, N - 1)) {}
  consteval Name(std::string_view s) : s_(s) {
    if (name_problem(s.substr(0, 2) == "./" ? s.substr(2) : s))
      detail::
          a_name_is_1_to_63_chars_of_letters_digits_underscore_dot_dash_in_parts_joined_by_slash();
  }
  std::string str() const { return std::string(s_); }

private:
  std::string_view s_;
};
// A name known only at run time: checked when the component registers.
struct RuntimeName {
  std::string name;
};

// A port's meaning range, for people and tools (not enforced on writes). {}: none.
struct Range {
  double min = 0, max = 0;
  consteval Range() = default;
  consteval Range(double lo, double hi) : min(lo), max(hi) {
    if (lo > hi)
      detail::a_default_lies_within_its_range_and_min_is_not_above_max();
  }
};

// A parameter's default and range: {2.0, 0, 20}; a switch: {true}.
template <class T> struct Default {
  T value{}, min{}, max{};
  consteval Default(T v) requires std::is_same_v<T, bool> : value(v), min(false), max(true) {}
  consteval Default(T v, T lo, T hi) : value(v), min(lo), max(hi) {
    if (!(lo <= v && v <= hi))
      detail::a_default_lies_within_its_range_and_min_is_not_above_max();
  }
};

// An input read as the previous tick left it (B-Human's USES): feedback that must not order the
// reader after its writer, e.g. a parent reading the status of a child it commands.
enum class Flow { ordered, feedback };

std::string contract_json(const Contract &c);

// A rename an instance runs with (--remap FROM=TO; a launch entry's remap = {FROM = "TO"}): every
// name whose first parts are FROM (FROM itself, or FROM/...) is TO/... instead — its ports, its
// children, its actuators and their commands, and the names its verbs are given; the longest FROM
// that matches wins. Code never changes: a second FollowBall tree on one blackboard is the same
// binaries with their components and their robot's variables renamed
// (launch/followball_second_robot.toml).
struct Remap {
  std::string from, to;
};
// "FROM=TO", two variable names; one line naming the input otherwise.
Result<Remap> parse_remap(std::string_view s);
std::string remapped(std::string_view name, const std::vector<Remap> &rules);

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
  else if constexpr (std::is_same_v<T, std::vector<double>> || Record<T>)
    return Type::vector;
  else if constexpr (std::is_same_v<T, BlobRef>) // read its bytes with bb().view(handle())
    return Type::blob;
  else
    static_assert(!sizeof(T), "a port is bool, std::int64_t, double, std::string, "
                              "std::vector<double>, an FB_RECORD struct or fb::BlobRef");
}

// What a member declares (declares = false: it refers to a port the static contract lists).
struct Decl {
  bool declares = false;
  std::string doc;
  double min = 0, max = 0, def = 0;
  bool feedback = false;
  std::vector<std::string> fields;
};
template <class T> Decl port_decl(std::string doc, Range r, Flow f = Flow::ordered) {
  Decl d{true, std::move(doc), r.min, r.max, 0, f == Flow::feedback, {}};
  if constexpr (Record<T>)
    d.fields = record_fields(T::fb_record_fields);
  return d;
}

// What Input, Output and Param share: the member registers itself with its component when
// constructed; the runtime adds its declaration to the contract and binds it (finds its handle).
class Binding {
public:
  enum Kind { input, output, param };
  Binding(Component *c, Kind k, std::string name, Type t, Decl d);
  Binding(const Binding &) = delete;
  Binding &operator=(const Binding &) = delete;
  Kind kind() const { return kind_; }
  Type type() const { return type_; }
  const std::string &declared() const { return name_; } // as the member was given it
  const Decl &decl() const { return decl_; }
  Handle handle() const { return h_; }

protected:
  Component *c_;
  Handle h_;
  // Never written (seq 0): not_found; older than max_age_s: timeout. Sets age_s either way.
  Status check_age(std::uint64_t seq, std::uint64_t stamp_ns, double max_age_s,
                   double &age_s) const;
  void count_write(const Status &st) const;
  Error not_a_record(std::size_t got) const;

private:
  friend class ::fb::Component;
  friend class ::fb::Runtime;
  Kind kind_;
  std::string name_;
  Type type_;
  Decl decl_;
};
} // namespace detail

// An input port: Input<double> pan{this, "./pan", "pan error", {-1, 1}}.
template <class T> class Input : public detail::Binding {
public:
  Input(Component *c, Name n, std::string doc, Range r = {}, Flow f = Flow::ordered)
      : Binding(c, input, n.str(), detail::port_type<T>(),
                detail::port_decl<T>(std::move(doc), r, f)) {}
  Input(Component *c, Name n) : Binding(c, input, n.str(), detail::port_type<T>(), {}) {}
  Input(Component *c, RuntimeName n) : Binding(c, input, n.name, detail::port_type<T>(), {}) {}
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
  Output(Component *c, Name n, std::string doc, Range r = {})
      : Binding(c, output, n.str(), detail::port_type<T>(),
                detail::port_decl<T>(std::move(doc), r)) {}
  Output(Component *c, Name n) : Binding(c, output, n.str(), detail::port_type<T>(), {}) {}
  Output(Component *c, RuntimeName n, std::string doc)
      : Binding(c, output, n.name, detail::port_type<T>(),
                detail::port_decl<T>(std::move(doc), {})) {}
  void write(const T &v) const { count_write(try_write(v)); }
  Status try_write(const T &v) const;
};

// A parameter (Name/param/P): its current value, range-checked by activate/modulate.
template <class T> class Param : public detail::Binding {
  static_assert(std::is_same_v<T, bool> || std::is_same_v<T, std::int64_t> ||
                    std::is_same_v<T, double>,
                "a parameter is bool, std::int64_t or double");

public:
  Param(Component *c, Name n, Default<T> d, std::string doc)
      : Binding(c, param, n.str(), detail::port_type<T>(),
                {true, std::move(doc), double(d.min), double(d.max), double(d.value)}) {}
  Param(Component *c, Name n) : Binding(c, param, n.str(), detail::port_type<T>(), {}) {}
  Param(Component *c, RuntimeName n) : Binding(c, param, n.name, detail::port_type<T>(), {}) {}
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
  // What a name in this component's code means where it runs: "./x" is Name/x, any other name as
  // the instance's --remap rules rename it. The verbs below and the typed members resolve theirs.
  std::string resolve(std::string_view name) const;
  double now_s() const { return double(bb_->now_ns()) / 1e9; }
  std::uint64_t steps() const { return steps_; }

  // A parent's verbs, held in this component's name.
  Status activate(std::string_view child, const Settings &s = {});
  Status deactivate(std::string_view child);
  Status modulate(std::string_view child, const Settings &s);
  Status connect(std::string_view src, std::string_view dst, double gain = 1, double offset = 0);
  Status disconnect(std::string_view dst);

private:
  friend class Runtime;
  friend class detail::Binding;
  Blackboard *bb_ = nullptr;
  Contract contract_;
  std::vector<Remap> remap_;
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
    if constexpr (Record<T>) {
      auto *v = std::get_if<std::vector<double>>(&r->value);
      if (in.seq != 0 && (!v || !from_vector(*v, in.value)))
        return not_a_record(v ? v->size() : 0);
    } else if (auto *v = std::get_if<T>(&r->value)) {
      in.value = std::move(*v);
    }
  }
  if (auto st = check_age(in.seq, stamp, max_age_s, in.age_s); !st)
    return st.error();
  return in;
}

template <class T> Status Output<T>::try_write(const T &v) const {
  if constexpr (Record<T>)
    return c_->bb().write(h_, to_vector(v));
  else
    return c_->bb().write(h_, v);
}

template <class T> T Param<T>::get() const {
  auto r = c_->bb().read_as<T>(h_);
  return r ? r->value : T{};
}

struct RunOptions {
  std::string blackboard;   // "" = $FB_BLACKBOARD or default
  std::string name;         // "" = the contract's
  bool reattach = false;    // when fbd goes away, wait for a new one, register afresh (inactive)
  double heartbeat_ms = 0;  // while active; 0 = 3 periods + 100 ms
  std::vector<Remap> remap; // applied to the contract's name too, unless `name` is given
};

// Parses --blackboard/-b NAME, --name NAME, --remap FROM=TO (repeatable), --reattach,
// --heartbeat-ms MS, --contract, --help;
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
