// The Nao's actuators, declared once: the variables that command each and the value that leaves
// the robot safe. A component that holds one (Contract::actuators) is the only writer of its
// commands; when it is deactivated, dies or hangs, these safe values are written at once (by fbd
// for a death), and backends treat commands older than their timeout as these values too.
#pragma once

#include <vector>

#include "fb/activation.hpp"
#include "fb/nao/io.hpp"
#include "fb/nao/joints.hpp"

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
// The body's joints (fb/nao/joints.hpp): the standing posture at full stiffness holds it up.
inline ActuatorSpec body() {
  std::vector<double> stand(kStandPosture.begin(), kStandPosture.end());
  return {"body",
          {{std::string(kJointCommand), Value{stand}},
           {std::string(kJointStiffness), Value{std::vector<double>(v6::kJoints, 1.0)}}}};
}
inline std::vector<ActuatorSpec> actuators() {
  return {legs(), head(), body()};
}

// Backends call it at start, so the commands are guarded before any component registers; a
// backend with joints (the articulated simulator, LoLA) guards the body's too. A second robot's
// (ns "nao2"): nao2/legs commanded by nao2/Walk/target, and so on (its tree runs with --remap).
inline Status declare_actuators(Blackboard &bb, bool with_body = false,
                                const std::string &ns = "") {
  auto under = [&](const std::string &n) { return ns.empty() ? n : ns + "/" + n; };
  for (auto a : actuators()) {
    if (a.name == "body" && !with_body)
      continue;
    a.name = under(a.name);
    for (auto &c : a.commands)
      c.var = under(c.var);
    if (auto st = declare_actuator(bb, a); !st)
      return st;
  }
  return {};
}

} // namespace fb::nao
