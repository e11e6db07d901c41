// The Nao's actuators, declared once: the variables that command each and the value that leaves
// the robot safe. A component that holds one (Contract::actuators) is the only writer of its
// commands; when it is deactivated, dies or hangs, these safe values are written at once (by fbd
// for a death), and backends treat commands older than their timeout as these values too.
#pragma once

#include <vector>

#include "fb/activation.hpp"
#include "fb/nao/io.hpp"

namespace fb::nao {

// The walk: [vx, vy, wtheta] = 0 stops it (ALMotion setWalkTargetVelocity(0, 0, 0)).
inline ActuatorSpec legs() {
  return {"legs", {{std::string(kWalkTarget), Value{std::vector<double>{0, 0, 0}}}}};
}
// The neck: zero joint velocities hold it where it is.
inline ActuatorSpec head() {
  return {
      "head",
      {{std::string(kHeadYawVelocity), Value{0.0}}, {std::string(kHeadPitchVelocity), Value{0.0}}}};
}
inline std::vector<ActuatorSpec> actuators() {
  return {legs(), head()};
}

// Backends call it at start, so the commands are guarded before any component registers.
inline Status declare_actuators(Blackboard &bb) {
  for (auto &a : actuators())
    if (auto st = declare_actuator(bb, a); !st)
      return st;
  return {};
}

} // namespace fb::nao
