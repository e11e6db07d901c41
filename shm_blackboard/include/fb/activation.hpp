// The activation tree (the paper's §IV): which components are active, who activated them, which
// actuators they hold. Kept in the segment and changed only under its robust lock, so granting is
// atomic across processes: of two activations racing for the same actuator, exactly one wins.
//
// A component is registered by its own process (fb::run_component does it). Any process may then
// activate, deactivate and modulate it: a parent component, or an operator (fbctl), whose hold
// lasts until an explicit deactivate. Holds are counted: a component held by two parents stays
// active until both let go. When a holder deactivates or dies, what it activated is released
// recursively unless another holder still holds it.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fb/blackboard.hpp"

namespace fb {

inline constexpr int kMaxComponents = 64;
inline constexpr int kMaxHolders = 8;
inline constexpr int kMaxActuatorsPerComponent = 4;
inline constexpr int kMaxParams = 32;
inline constexpr double kMaxFreqHz = 1000; // a component steps at (0, kMaxFreqHz]

enum class ComponentState : std::uint32_t {
  not_running = 0, // never registered, or its process exited cleanly
  inactive,
  active,
  deactivating, // asked to stop; runs on_deactivate, then releases its actuators
  crashed,      // its process died while registered
  error,        // its step() threw while active: stopped, actuators at their safe values; the
                // message is Name/error. Activatable again (a retry), like inactive.
};
const char *state_name(ComponentState s);

// An actuator and the variables that command it, each with the value that leaves the robot
// safe (a stopped walk, a still neck). While a component holds the actuator only its process may
// write those variables; when the holder is deactivated, dies or is seen hung, the safe values
// are written at once (by fbd for a death). An actuator named without commands is still
// arbitrated, but nothing guards or resets its variables. The Nao's are in fb/nao/actuators.hpp.
struct ActuatorCommand {
  std::string var;
  Value safe; // bool, int, double, or a vector of up to 8 doubles
};
struct ActuatorSpec {
  std::string name;
  std::vector<ActuatorCommand> commands;
  ActuatorSpec() = default;
  ActuatorSpec(const char *n) : name(n) {}
  ActuatorSpec(std::string n, std::vector<ActuatorCommand> c = {})
      : name(std::move(n)), commands(std::move(c)) {}
};
inline constexpr int kMaxCommandsPerActuator = 4;

struct ParamSpec {
  std::string name;
  Type type = Type::float64; // bool, int or double
  double def = 0, min = 0, max = 0;
  std::string doc;
};

struct Holder {
  std::string name;      // a component's name, or the operator's ("fbctl")
  bool component = true; // false: an operator hold
};

struct ComponentInfo {
  std::string name;
  ComponentState state = ComponentState::not_running;
  std::int32_t pid = 0;
  bool alive = false; // its process runs
  bool hung = false;  // its process missed its heartbeat: actuators released, safe values out
  double freq_hz = 0;
  std::vector<std::string> actuators;
  std::vector<Holder> holders;  // who activated it (empty unless active/deactivating)
  std::vector<Holder> previous; // holders when it crashed, for a restart to restore
  std::vector<ParamSpec> params;
  std::uint64_t activations = 0; // times it went active
};

// Parameters and frequency an activation or a modulation sets. freq_hz 0: keep.
struct Settings {
  double freq_hz = 0;
  std::vector<std::pair<std::string, Value>> params;
};

// Declares an actuator's commands and safe values (backends do it at start; registering a
// component that names the actuator does it too). The same spec again is fine; another is refused.
Status declare_actuator(Blackboard &bb, const ActuatorSpec &a);
// Anyone. requester: the activating component's name, or an operator name with operator=true.
// Returns once the component's process has started stepping (or refused: its Name/error), so a
// component that cannot run never reads as activated.
Status activate(Blackboard &bb, std::string_view child, std::string_view requester,
                bool operator_hold, const Settings &s = {},
                Deadline wait_release = after(std::chrono::seconds(1)));
// A component requester drops its hold; an operator drops every hold (forces it off).
Status deactivate(Blackboard &bb, std::string_view child, std::string_view requester,
                  bool operator_hold);
// Drops only the holds named requester (component or operator), never anyone else's: what a
// launcher attached to a live system uses to undo exactly its own activations.
Status release_hold(Blackboard &bb, std::string_view child, std::string_view requester);
// An operator tool's deactivate (fbctl, fbctl --remote through fb-bridge): drops REQUESTER's
// own hold, so what fb-launch or a parent activated stays active; with force every hold (the
// operator's override). Without force, when REQUESTER holds none: refused, naming the holders.
Status operator_deactivate(Blackboard &bb, std::string_view child, std::string_view requester,
                           bool force);
// disconnect(dst) unless DST is in an active component's namespace (Name/...: it reads or writes
// it now, and would change under it): refused naming the component, unless force.
Status operator_disconnect(Blackboard &bb, std::string_view dst, bool force);
// Range-checked writes of Child/param/P and Child/freq; nothing is written if any is bad.
Status modulate(Blackboard &bb, std::string_view child, const Settings &s);

Result<ComponentInfo> component(const Blackboard &bb, std::string_view name);
std::vector<ComponentInfo> components(const Blackboard &bb);

} // namespace fb
