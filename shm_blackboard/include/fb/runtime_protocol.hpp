// The component runtime's side of the registry (fb::run_component's, components/runtime/src/):
// registering, ticking, refusing and failing. Not the user's API (fb/activation.hpp's verbs are),
// and not installed with the SDK.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "fb/activation.hpp"

namespace fb {

// What a component's process registers (the runtime fills it from the component's Contract).
struct Registration {
  std::string name;
  double default_hz = 10;
  int order = 0; // step order within a lockstep tick
  std::vector<ActuatorSpec> actuators;
  std::vector<ParamSpec> params;
};

// The component side (normally through fb::run_component).
Status register_component(Blackboard &bb, const Registration &r);
// After on_deactivate: state inactive, actuators released.
Status finish_deactivation(Blackboard &bb, std::string_view name);
// A clean exit: state exited, holds and actuators released.
Status unregister_component(Blackboard &bb, std::string_view name);
// The runtime has (true) or has dropped (false) its periodic subscription while active.
Status set_ticking(Blackboard &bb, std::string_view name, bool ticking);

// The component side: an activation this process cannot honour (e.g. no subscription left). The
// message goes to Name/error, the holds and actuators are released, the state is inactive, and
// the activate() that waits for the component to start returns it.
Status refuse_activation(Blackboard &bb, std::string_view name, std::string_view why);
// The component side: step() failed while active. As refuse_activation, but the state is
// error (shown by fbctl ps) until the next activation.
Status fail_component(Blackboard &bb, std::string_view name, std::string_view why);

} // namespace fb
